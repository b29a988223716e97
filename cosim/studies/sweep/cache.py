"""Per-process FMU instances of the sweeps: one per FMU and thread, reused run after run.

Repeated instantiation leaks in long fmpy sessions, so each worker thread
extracts and instantiates the FMU once and serves every run with
``fmi2Reset`` plus a new initialization.  The instances are freed by the
worker plugin (:mod:`cosim.studies.sweep.plugin`) at worker shutdown and by an
``atexit`` hook.

A run holds its instance's lock (:func:`plant_in_use`), and :func:`release_plants`
takes it before freeing the instance: a Dask worker closes (its plugin's
teardown runs on the event loop's thread) while its task thread may still be in
a run, after a sweep was interrupted, and freeing an instance in the middle of
its doStep corrupts the worker's heap (seen: glibc's ``malloc_consolidate():
unaligned fastbin chunk detected`` at a Ctrl-C).
"""

from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import sys
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path

from cosim.fmu import release_extracted
from cosim.plant import FmuPlant

_PLANTS: dict[tuple[str, int], FmuPlant] = {}
_IN_USE: dict[tuple[str, int], threading.Lock] = {}  # held while a run uses the instance
_PLANTS_LOCK = threading.Lock()
#: How long :func:`release_plants` waits for a run to end before it leaves that
#: instance to the process's exit [s]: a run of a sweep takes well under a second.
RELEASE_WAIT = 30.0


def fmu_digest(fmu_bytes: bytes) -> str:
    """SHA-256 of an FMU archive: the key of the per-process instance cache."""
    return hashlib.sha256(fmu_bytes).hexdigest()


def _sweep_log(instance: str, status: str, category: str, message: str) -> None:
    """FMU log messages on stderr, except discarded steps.

    A discarded step ends its run as diverged, which the CSV records; with
    thousands of runs its message would only bury the progress bar.
    """
    if status != "discard":
        print(f"[{instance}] {status} {category}: {message}", file=sys.stderr)


def cached_plant(digest: str, fmu_bytes: bytes) -> FmuPlant:
    """This thread's instance of the FMU ``fmu_bytes``, created on first use.

    One instance per FMU and thread (a LocalCluster worker has one thread);
    :func:`release_plants` frees them.
    """
    key = (digest, threading.get_ident())
    with _PLANTS_LOCK:
        plant = _PLANTS.get(key)
    if plant is not None:
        return plant
    folder = tempfile.mkdtemp(prefix="furuta-sweep-")
    try:
        path = Path(folder) / "FurutaPendulum.fmu"
        path.write_bytes(fmu_bytes)
        plant = FmuPlant(path, instance_name=f"sweep-{os.getpid()}", log=_sweep_log)
    finally:
        # FmuPlant has extracted its own copy; the archive is not needed any more.
        shutil.rmtree(folder, ignore_errors=True)
    with _PLANTS_LOCK:
        _PLANTS[key] = plant
        _IN_USE.setdefault(key, threading.Lock())
    return plant


@contextmanager
def plant_in_use(digest: str, fmu_bytes: bytes):
    """This thread's instance (:func:`cached_plant`), held for one run."""
    plant = cached_plant(digest, fmu_bytes)
    with _PLANTS_LOCK:
        lock = _IN_USE.setdefault((digest, threading.get_ident()), threading.Lock())
    with lock:
        yield plant


def _drop_plant(digest: str) -> None:
    """Free this thread's instance (after a failed run, outside :func:`plant_in_use`)."""
    with _PLANTS_LOCK:
        plant = _PLANTS.pop((digest, threading.get_ident()), None)
    if plant is not None:
        plant.close()


def release_plants() -> int:
    """Free every cached FMU instance of this process and the extracted FMUs; returns
    how many instances."""
    with _PLANTS_LOCK:
        plants = [(plant, _IN_USE.get(key)) for key, plant in _PLANTS.items()]
        _PLANTS.clear()
    freed = 0
    for plant, lock in plants:
        # A run in progress on another thread ends first; one that does not end
        # keeps its instance (freed with the process) rather than crash it.
        if lock is None or lock.acquire(timeout=RELEASE_WAIT):
            try:
                plant.close()
                freed += 1
            finally:
                if lock is not None:
                    lock.release()
    release_extracted()  # cosim.fmu keeps each extracted FMU for the next instance
    return freed


atexit.register(release_plants)
