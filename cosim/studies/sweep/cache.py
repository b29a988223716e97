"""Per-process FMU instances of the sweeps: one per FMU and thread, reused run after run.

Repeated instantiation leaks in long fmpy sessions, so each worker thread
extracts and instantiates the FMU once and serves every run with
``fmi2Reset`` plus a new initialization.  The instances are freed by the
worker plugin (:mod:`cosim.studies.sweep.plugin`) at worker shutdown and by an
``atexit`` hook.
"""

from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import sys
import tempfile
import threading
from pathlib import Path

from cosim.fmu import release_extracted
from cosim.plant import FmuPlant


_PLANTS: dict[tuple[str, int], FmuPlant] = {}
_PLANTS_LOCK = threading.Lock()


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
    return plant


def _drop_plant(digest: str) -> None:
    with _PLANTS_LOCK:
        plant = _PLANTS.pop((digest, threading.get_ident()), None)
    if plant is not None:
        plant.close()


def release_plants() -> int:
    """Free every cached FMU instance of this process and the extracted FMUs; returns
    how many instances."""
    with _PLANTS_LOCK:
        plants = list(_PLANTS.values())
        _PLANTS.clear()
    for plant in plants:
        plant.close()
    release_extracted()  # cosim.fmu keeps each extracted FMU for the next instance
    return len(plants)


atexit.register(release_plants)
