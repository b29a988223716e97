"""Execution of a sweep's runs: in this process, or on Dask.

Execution
---------
On a Dask LocalCluster (one process per worker, one thread each) or on an
existing cluster (``scheduler``).  The FMU's bytes go to each worker once (as
the result of a task, so that they survive the loss of workers); each worker
thread extracts and instantiates the FMU once and serves every run with
``fmi2Reset`` plus a new initialization (repeated instantiation leaks in long
fmpy sessions).  The FMU's messages go to stderr, except those of discarded
steps (the CSV records the divergence).  The instances are freed by a worker
plugin (:mod:`cosim.studies.sweep.plugin`) at worker shutdown and by an
``atexit`` hook (:mod:`cosim.studies.sweep.cache`).  ``workers=0`` runs
everything in this process, without Dask.
"""

from __future__ import annotations

import math
import os

import numpy as np
from furuta_model import TIME_TOLERANCE

from cosim import interrupts, registry
from cosim.config import Scenario
from cosim.fmu import FmuError
from cosim.loop import run_closed_loop
from cosim.registry import ControllerFailure, ControllerSpecError
from cosim.run_rules import RunResult

from ..metrics import THETA2_BAND, compute_metrics
from .axes import SweepError, SweepSpecError
from .cache import _drop_plant, fmu_digest, plant_in_use, release_plants
from .plan import PlannedRun

#: Final window over which |theta2| must stay below the band for ``stabilized`` [s].
STABILIZED_WINDOW = 1.0
#: The window starts at t_end - STABILIZED_WINDOW; logged times are k h computed
#: in floating point, a few ulp off the grid, so the window edge gets the grid's
#: tolerance (furuta_model.TIME_TOLERANCE, taken in seconds) as slack.

# Runs are grouped into tasks of about this much work [s]: Dask costs the
# master process ~5 ms of CPU per task (scheduler and client), which on 2
# cores slows the workers down (measured: 49.5 ms per 10 s run with one run
# per task, 38.5 ms with 0.25 s tasks, 34.4 ms for the bare loop).  The price:
# a batch reaches the file when it returns, so an interruption loses at most
# this much computation per worker (not a row of the file).
_TARGET_TASK_SECONDS = 0.25
# Rough cost of one communication step through the FMU in a sweep [s]
# (benchmarks/bench_closed_loop.py: ~25 us per step without the CSV).
_STEP_COST_ESTIMATE = 28e-6
_MAX_BATCH = 32
# What a LocalCluster's processes do besides the runs, made rare: on 2 cores
# every CPU second of the master (scheduler, nannies, client) or of a worker's
# event loop is taken from the simulations.  Measured with an idle cluster of 2
# workers: the master used 30 ms of CPU per second with Dask's defaults and
# 9 ms with these, each worker 19 ms and 4 ms.  The event-loop health check
# (tick, every 20 ms by default in every server) costs most; work stealing is
# not needed (batches of equal runs, queued on the scheduler); the nannies'
# memory monitor and the system monitor need not sample 10 and 2 times a second.
_LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.interval": "10s",
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.scheduler.work-stealing": False,
}


def stabilized(
    result: RunResult,
    window: float = STABILIZED_WINDOW,
    band: float = THETA2_BAND,
    wrap: bool = False,
) -> bool:
    """True when the run did not diverge and |theta2| < ``band`` [rad] in the final ``window`` [s].

    ``wrap``: theta2 wrapped to [-pi, pi) first (a full-circle controller,
    which may balance the pendulum a turn or more away from where it started).
    """
    if result.diverged:
        return False
    columns = result.columns()
    t = columns["time"]
    theta2 = columns["theta2"]
    if wrap:
        theta2 = np.mod(theta2 + np.pi, 2.0 * np.pi) - np.pi
    last = t >= t[-1] - window - TIME_TOLERANCE
    return bool(np.all(np.abs(theta2[last]) < band))


def sweep_outcome(scenario: Scenario, result: RunResult) -> dict:
    """The sweep's outcome columns (:data:`~cosim.studies.sweep.spec.OUTCOME_COLUMNS`) of a run."""
    wrap = registry.full_circle(scenario.controller)
    metrics = compute_metrics(result.columns(), scenario.theta1_ref, result.diverged, wrap)
    return {
        "stabilized": stabilized(result, wrap=wrap),
        "diverged_at": result.diverged_at,
        **metrics,
    }


def run_outcome(scenario: Scenario, plant, score=sweep_outcome) -> dict:
    """Run ``scenario`` on a (reused) plant driver and return ``score(scenario, result)``.

    The plant is reset first (``fmi2Reset``), so any driver that has served
    earlier runs, or none, gives the result of a fresh instance.  ``score``:
    the sweep's outcome columns by default, or a study's own (a module-level
    function, so that it travels to Dask workers by name).
    """
    plant.reset()
    return score(scenario, run_closed_loop(scenario, plant))


def run_batch(batch: list, fmu: bytes, digest: str, score=sweep_outcome) -> list:
    """Run ``[(index, scenario), ...]`` on this thread's FMU instance (the Dask task).

    ``score`` makes each run's outcome (:func:`run_outcome`).

    Returns
    -------
    list of (index, outcome dict or None, error message)
        A run the plant failed (:class:`cosim.fmu.FmuError`) has no outcome
        and a message; the instance is then replaced for the next run.  So has
        a run whose controller refused its settings or failed (a plug-in's
        exception).
    """
    out = []
    for index, scenario in batch:
        try:
            with plant_in_use(digest, fmu) as plant:
                out.append((index, run_outcome(scenario, plant, score), ""))
        except FmuError as exc:
            _drop_plant(digest)
            out.append((index, None, str(exc)))
        except (ControllerFailure, ControllerSpecError) as exc:
            out.append((index, None, str(exc)))
    return out


# -- executors ----------------------------------------------------------------------


def _fmu_payload(fmu_bytes: bytes) -> bytes:
    """The FMU archive, as the result of a Dask task (see :meth:`DaskExecutor.run`)."""
    return fmu_bytes


def default_workers() -> int:
    """Number of usable cores."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _ctrl_c_held():
    """Hold a Ctrl-C (SIGINT) or SIGTERM until the block is over; yields a list that
    records them (:func:`cosim.interrupts.deferred`).

    The FMU's slave runs in this interpreter: a KeyboardInterrupt raised while
    its Python code runs is an exception inside the slave, which pythonfmu 0.7
    answers with fmi2Fatal and a crash of this process (``docs/dev/pythonfmu.md``,
    defect 1; seen: exit by SIGSEGV instead of 130).  Only the main thread
    receives signals, so elsewhere nothing is held.
    """
    return interrupts.deferred()


class InlineExecutor:
    """Runs the batches in this process, one after the other, without Dask.

    A Ctrl-C is held while a batch runs (:func:`_ctrl_c_held`) and raised as
    KeyboardInterrupt once the batch's rows are handed over.
    """

    workers = 0
    description = "in this process"

    def run(self, batches: list, fmu_bytes: bytes, score=sweep_outcome):
        """Yield ``(batch, results, "")`` per batch, in order (``score``: :func:`run_batch`)."""
        digest = fmu_digest(fmu_bytes)
        try:
            for batch in batches:
                with _ctrl_c_held() as interrupted:
                    results = run_batch(batch, fmu_bytes, digest, score)
                yield batch, results, ""
                if interrupted:
                    interrupts.raise_signal(interrupted[-1])
        finally:
            release_plants()

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class DaskExecutor:
    """Runs the batches on a Dask cluster: a new LocalCluster, or one at ``scheduler``.

    Parameters
    ----------
    workers : int, optional
        LocalCluster workers (processes, one thread each); default the core count.
    scheduler : str, optional
        Address of an existing scheduler (``tcp://host:8786``) instead.
    client : distributed.Client, optional
        An existing client to use (not closed by :meth:`close`).

    Raises
    ------
    SweepError
        If the cluster cannot be started or reached.
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None, client=None):
        import logging

        from distributed import Client, LocalCluster

        from .plugin import FmuCachePlugin

        self._cluster = None
        self._own_client = client is None
        try:
            if client is not None:
                self.client = client
            elif scheduler:
                # Dask's distributed.comm.timeouts.connect bounds the wait (30 s default).
                self.client = Client(scheduler)
            else:
                import dask

                n = default_workers() if workers is None else workers
                # The workers inherit this configuration when they start: no
                # statistical profiler (it samples the simulating thread 100
                # times a second) and a slower system monitor (there is no
                # dashboard to feed); on 2 cores the master's CPU is the workers'.
                # A terminal's Ctrl-C reaches the whole process group: the worker
                # processes, started with SIGINT ignored, keep ignoring it (their
                # FMUs would take it inside the slave); the master stops them.
                with dask.config.set(_LOCAL_CLUSTER_CONFIG), interrupts.sigint_ignored():
                    self._cluster = LocalCluster(
                        n_workers=n,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=":0",
                        silence_logs=logging.ERROR,
                    )
                self.client = Client(self._cluster)
            self.client.register_plugin(FmuCachePlugin(), name=FmuCachePlugin.name)
        except (OSError, ValueError) as exc:  # TimeoutError is an OSError
            self.close()
            where = f"the Dask scheduler at {scheduler}" if scheduler else "a Dask LocalCluster"
            raise SweepError(f"cannot use {where}: {exc}") from exc
        info = self.client.scheduler_info()["workers"]
        self.workers = sum(w.get("nthreads", 1) for w in info.values())
        self.description = (
            f"on the Dask cluster at {scheduler}" if scheduler else "on a Dask LocalCluster"
        ) + f", {len(info)} workers, {self.workers} threads"

    def run(self, batches: list, fmu_bytes: bytes, score=sweep_outcome):
        """Yield ``(batch, results, error)`` per batch as they complete (``score``:
        :func:`run_batch`).

        A batch whose workers were lost too often (Dask's KilledWorker) has
        ``results`` None and a message.  Unfinished tasks are cancelled when
        the generator is closed (an interruption).
        """
        from concurrent.futures import CancelledError

        from distributed import KilledWorker, as_completed

        client = self.client
        digest = fmu_digest(fmu_bytes)
        # The FMU's bytes as a task, not scattered data: each worker fetches
        # them once, and if every copy is lost with its workers the scheduler
        # recomputes them from the task itself.
        fmu = client.submit(_fmu_payload, fmu_bytes, pure=False)
        futures = client.map(run_batch, batches, fmu=fmu, digest=digest, score=score, pure=False)
        batch_of = {f.key: b for f, b in zip(futures, batches)}
        # This process runs no FMU (the workers do): Ctrl-C stops it at once.
        try:
            with interrupts.immediate():
                for future in as_completed(futures):
                    batch = batch_of[future.key]
                    try:
                        results = future.result()
                    except KilledWorker as exc:
                        yield batch, None, f"lost its worker too often ({exc})"
                    else:
                        yield batch, results, ""
                    future.release()
        except (OSError, CancelledError) as exc:
            # The scheduler went away, or Dask gave up on tasks (their data lost).
            raise SweepError(f"the Dask cluster failed: {exc}") from exc
        finally:
            client.cancel(futures)
            fmu.release()

    def close(self) -> None:
        """Close the client and the LocalCluster this executor started."""
        client = getattr(self, "client", None)
        try:
            if client is not None and self._own_client:
                client.close()
        finally:
            if self._cluster is not None:
                self._cluster.close()
                self._cluster = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def open_executor(workers: int | None = None, scheduler: str | None = None):
    """An executor for :func:`run_sweep`: inline for ``workers=0``, else Dask."""
    if workers is not None and workers < 0:
        raise SweepSpecError(f"--workers must be >= 0, got {workers}")
    if workers == 0 and not scheduler:
        return InlineExecutor()
    return DaskExecutor(workers=workers, scheduler=scheduler)


def batches(runs: list[PlannedRun], workers: int) -> list[list]:
    """The runs as tasks of ``[(index, scenario), ...]``, about 0.25 s of work each."""
    if not runs:
        return []
    n_steps = max(r.scenario.n_steps for r in runs)
    size = max(1, min(_MAX_BATCH, int(_TARGET_TASK_SECONDS / (n_steps * _STEP_COST_ESTIMATE))))
    # At least a few tasks per worker, so that the load balances.
    size = max(1, min(size, math.ceil(len(runs) / (4 * max(1, workers)))))
    return [[(r.index, r.scenario) for r in runs[i : i + size]] for i in range(0, len(runs), size)]
