"""``python -m cosim sweep``: parameter sweeps and Monte Carlo runs of the closed loop on Dask.

Specification
-------------
A sweep is a preset (:data:`cosim.config.PRESETS`) plus *axes*, each a name
and a list of values (``--grid NAME=START:STOP:COUNT``, inclusive and evenly
spaced, or ``--grid NAME=v1,v2,...``); the grid points are the Cartesian
product of the axes.  Axis names:

==========================  ================================================
name                        meaning
==========================  ================================================
``theta2_0``, ``lambda_u``  any run setting of :data:`cosim.config.SCENARIO_KEYS`
... (not ``controller``)    with underscores; ``controller`` is ``--controllers``
``plant.NAME``              a parameter of the true plant (the FMU's), NAME one
                            of ``m2 l1 l2 I1 I2 c1 c2 g``
``model_error.NAME``        relative error of one parameter of the controller's
                            model (NAME one of ``m2 l1 l2 I1 I2``); not with
                            Monte Carlo, whose draws set these
``param_error_max``         the Monte Carlo bound E; Monte Carlo only
==========================  ================================================

An axis with one value fixes a setting.  Monte Carlo (``monte_carlo`` = N > 0)
adds N *samples* per grid point: sample k draws, independently, a relative
error in [-E, E] for each of m2 l1 l2 I1 I2 of the controller's model
(:attr:`cosim.config.Scenario.model_errors`; they replace ``param_error``).
All draws are made up front from ``numpy.random.default_rng(seed)``, in run
order, so they do not depend on how the runs are distributed.

Run order
---------
grid points (first axis slowest) x samples x controllers (in the order given).
A sample is run with every controller: the controllers are compared on the
same draws (common random numbers), which keeps the noise of the draws out of
their differences.  The run index is the position in this order.

Output CSV
----------
One row per run, ``run`` first, then the resolved scenario (``controller``;
with Monte Carlo ``sample`` and ``param_error_max``; the initial state,
``theta1_ref``, ``param_error``, the gains, ``t_end``, ``step``, ``plant.*``
and the effective ``model_error.*`` of each uncertain parameter), then the
outcome: ``stabilized`` (1 when the run did not diverge and |theta2| < 1 deg
during the last :data:`STABILIZED_WINDOW` s), ``diverged_at`` [s] (empty if
none), and the metrics of :func:`cosim.metrics.compute_metrics`
(``settling_time`` empty if never).  Numbers are in shortest round-trip form.

Finished rows are appended and flushed as they return from the workers
(fsync at most every :data:`FSYNC_INTERVAL` s; runs travel in batches of
about 0.25 s of computation, so an interruption costs at most that much work
per worker, never a row already written); at the end, or on an interruption, the file is
rewritten sorted by run index through a temporary file and a rename, so an
interruption at any moment leaves every finished run in the file.  A row cut
by a kill (no final newline) is not a finished run and is dropped on resume.
Because every row carries its whole scenario, ``resume`` checks each row
against the run of the same index and refuses a file made by another
specification.

Execution
---------
On a Dask LocalCluster (one process per worker, one thread each) or on an
existing cluster (``scheduler``).  The FMU's bytes go to each worker once (as
the result of a task, so that they survive the loss of workers); each worker
thread extracts and instantiates the FMU once and serves every run with
``fmi2Reset`` plus a new initialization (repeated instantiation leaks in long
fmpy sessions).  The FMU's messages go to stderr, except those of discarded
steps (the CSV records the divergence).  The instances are freed by a worker
plugin (:mod:`cosim.sweep_plugin`) at worker shutdown and by an ``atexit``
hook.  ``workers=0``
runs everything in this process, without Dask.
"""

from __future__ import annotations

import atexit
import csv
import hashlib
import itertools
import math
import os
import shutil
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from controllers import Variant, gain_names
from furuta_model import UNCERTAIN_PARAMETERS, parameter_names

from cosim.config import PRESETS, SCENARIO_KEYS, Scenario, ScenarioError, make_scenario, with_controller
from cosim.loop import RunResult, run_closed_loop
from cosim.plant import FmuPlant, PlantError
from cosim.results import atomic_open, check_writable

from ..metrics import SETTLING_BAND, compute_metrics
from .progress import Progress


class SweepSpecError(ValueError):
    """A sweep specification is invalid, or does not match the file to resume."""


class SweepError(RuntimeError):
    """The sweep could not be carried out (cluster unreachable or lost)."""


PLANT_PREFIX = "plant."
MODEL_ERROR_PREFIX = "model_error."
#: Axis and column of the Monte Carlo bound E.
ERROR_BOUND = "param_error_max"
#: Default Monte Carlo bound E: the paper's 15 % error.
DEFAULT_ERROR_BOUND = 0.15
#: Final window over which |theta2| must stay below the band for ``stabilized`` [s].
STABILIZED_WINDOW = 1.0
#: The window starts at t_end - STABILIZED_WINDOW; logged times are k h computed
#: in floating point, a few ulp off the grid, so the window edge gets this slack [s].
_TIME_SLACK = 1e-9
#: Seconds between two fsync calls of the output while rows are appended.
FSYNC_INTERVAL = 1.0
#: Outcome columns, after the scenario columns.
OUTCOME_COLUMNS = ("stabilized", "diverged_at", "settling_time", "iae_theta1", "iae_theta2",
                   "int_tau2", "tv_tau", "final_theta1")

_SCENARIO_SETTINGS = tuple(k for k in SCENARIO_KEYS if k != "controller")
_STATE_SETTINGS = tuple(k for k in _SCENARIO_SETTINGS if k.endswith("_0"))
_PLANT_AXES = tuple(PLANT_PREFIX + n for n in parameter_names())
_MODEL_ERROR_AXES = tuple(MODEL_ERROR_PREFIX + n for n in UNCERTAIN_PARAMETERS)
ALL_CONTROLLERS = tuple(v.value for v in Variant)

# Runs are grouped into tasks of about this much work [s]: Dask costs the
# master process ~5 ms of CPU per task (scheduler and client), which on 2
# cores slows the workers down (measured: 49.5 ms per 10 s run with one run
# per task, 38.5 ms with 0.25 s tasks, 34.4 ms for the bare loop).  The price:
# a batch reaches the file when it returns, so an interruption loses at most
# this much computation per worker (not a row of the file).
_TARGET_TASK_SECONDS = 0.25
# Rough cost of one communication step through the FMU [s] (benchmarks/bench_closed_loop.py).
_STEP_COST_ESTIMATE = 40e-6
_MAX_BATCH = 32
_LOCAL_CLUSTER_CONFIG = {"distributed.worker.profile.enabled": False,
                         "distributed.admin.system-monitor.interval": "2s"}


def axis_names(monte_carlo: bool) -> tuple[str, ...]:
    """The names accepted by ``--grid`` (with or without Monte Carlo)."""
    if monte_carlo:
        return (*_SCENARIO_SETTINGS, *_PLANT_AXES, ERROR_BOUND)
    return (*_SCENARIO_SETTINGS, *_PLANT_AXES, *_MODEL_ERROR_AXES)


# -- the specification ----------------------------------------------------------

@dataclass(frozen=True)
class GridAxis:
    """One axis of the grid: a setting name and its values, in order."""

    name: str
    values: tuple[float, ...]


def _number(name: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SweepSpecError(f"{name}: {text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise SweepSpecError(f"{name}: {text.strip()!r} is not a finite number")
    return value


def _check_axis_name(name: str) -> None:
    known = (*_SCENARIO_SETTINGS, *_PLANT_AXES, *_MODEL_ERROR_AXES, ERROR_BOUND)
    if name in known:
        return
    if name == "controller":
        raise SweepSpecError("controller is not a grid axis: use --controllers")
    hint = ""
    for candidate in (name.replace("-", "_"), PLANT_PREFIX + name):
        if candidate in known:
            hint = f" (did you mean {candidate!r}?)"
            break
    raise SweepSpecError(f"unknown sweep setting {name!r}{hint}; known: {', '.join(known)}")


def parse_grid(text: str) -> GridAxis:
    """Parse ``NAME=START:STOP:COUNT`` (inclusive, evenly spaced) or ``NAME=v1,v2,...``.

    Raises
    ------
    SweepSpecError
        On an unknown name, a malformed or non-finite value, COUNT < 1, an
        empty range or list, or a repeated value; the message names the axis.
    """
    name, sep, spec = text.partition("=")
    name, spec = name.strip(), spec.strip()
    if not sep or not name:
        raise SweepSpecError(f"{text!r}: expected NAME=START:STOP:COUNT or NAME=v1,v2,...")
    _check_axis_name(name)
    if not spec:
        raise SweepSpecError(f"{name}: empty range")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise SweepSpecError(f"{name}={spec}: a range is START:STOP:COUNT")
        start, stop = _number(name, parts[0]), _number(name, parts[1])
        try:
            count = int(parts[2])
        except ValueError:
            raise SweepSpecError(
                f"{name}: COUNT {parts[2].strip()!r} is not a whole number") from None
        if count < 1:
            raise SweepSpecError(f"{name}: COUNT must be >= 1, got {count}")
        if count == 1 and start != stop:
            raise SweepSpecError(f"{name}: COUNT = 1 needs START = STOP (or list the value)")
        if count > 1 and start == stop:
            raise SweepSpecError(f"{name}: empty range {start:g}:{stop:g} with COUNT = {count}")
        values = tuple(float(v) for v in np.linspace(start, stop, count))
    else:
        items = spec.split(",")
        if any(not item.strip() for item in items):
            raise SweepSpecError(f"{name}: empty value in the list {spec!r}")
        values = tuple(_number(name, item) for item in items)
    if len(set(values)) != len(values):
        raise SweepSpecError(f"{name}: repeated value in {spec!r}")
    return GridAxis(name, values)


def parse_controllers(text: str) -> tuple[str, ...]:
    """Parse ``smc-sat,smc-ann``: known variants, none repeated."""
    names = tuple(n.strip() for n in text.split(","))
    if not text.strip() or any(not n for n in names):
        raise SweepSpecError(f"--controllers: empty name in {text!r}")
    for n in names:
        if n not in ALL_CONTROLLERS:
            raise SweepSpecError(
                f"unknown controller {n!r}; known: {', '.join(ALL_CONTROLLERS)}")
    if len(set(names)) != len(names):
        raise SweepSpecError(f"--controllers: repeated controller in {text!r}")
    return names


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs; see the module docstring.

    Attributes
    ----------
    preset : str
        Base scenario (:data:`cosim.config.PRESETS`).
    axes : tuple of GridAxis
        Grid axes; the grid is their Cartesian product (one point if none).
    controllers : tuple of str
        Controller variants, each run on every grid point and sample.
    monte_carlo : int
        Monte Carlo samples per grid point; 0 for none.
    param_error_max : float
        Monte Carlo bound E on the relative model errors [1], unless
        ``param_error_max`` is an axis.
    seed : int
        Seed of ``numpy.random.default_rng`` for the draws.
    t_end : float or None
        Final time of every run [s] (None: the preset's).

    Raises
    ------
    SweepSpecError
        On an inconsistent specification (the message says what).
    """

    preset: str = "demo"
    axes: tuple[GridAxis, ...] = ()
    controllers: tuple[str, ...] = ALL_CONTROLLERS
    monte_carlo: int = 0
    param_error_max: float = DEFAULT_ERROR_BOUND
    seed: int = 0
    t_end: float | None = None

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            raise SweepSpecError(f"unknown preset {self.preset!r}; known: {', '.join(PRESETS)}")
        object.__setattr__(self, "axes", tuple(self.axes))
        object.__setattr__(self, "controllers", parse_controllers(",".join(self.controllers)))
        if isinstance(self.monte_carlo, bool) or not isinstance(self.monte_carlo, int) \
                or self.monte_carlo < 0:
            raise SweepSpecError(f"--monte-carlo must be a whole number >= 0, "
                                 f"got {self.monte_carlo!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise SweepSpecError(f"--seed must be a whole number >= 0, got {self.seed!r}")
        names = [a.name for a in self.axes]
        for name in names:
            if names.count(name) > 1:
                raise SweepSpecError(f"{name}: the axis is given twice")
        allowed = axis_names(self.monte_carlo > 0)
        for name in names:
            _check_axis_name(name)
            if name not in allowed:
                why = ("Monte Carlo draws the model errors" if self.monte_carlo
                       else "it is the Monte Carlo bound: add --monte-carlo N")
                raise SweepSpecError(f"{name} cannot be swept here: {why}")
        if self.monte_carlo and "param_error" in names:
            raise SweepSpecError("param_error cannot be swept with Monte Carlo: "
                                 "the draws replace it")
        self._check_bound(self.param_error_max)
        for axis in self.axes:
            if axis.name == ERROR_BOUND:
                for value in axis.values:
                    self._check_bound(value)
        if self.t_end is not None:
            if "t_end" in names:
                raise SweepSpecError("t_end is both --t-end and a grid axis")
            if not (math.isfinite(self.t_end) and self.t_end > 0):
                raise SweepSpecError(f"--t-end must be finite and > 0, got {self.t_end!r}")

    @staticmethod
    def _check_bound(value: float) -> None:
        # A relative error must stay > -1 (a model parameter must stay > 0).
        if not (math.isfinite(value) and 0.0 <= value < 1.0):
            raise SweepSpecError(f"{ERROR_BOUND} must be in [0, 1), got {value!r}")

    @property
    def n_points(self) -> int:
        """Number of grid points."""
        return math.prod(len(a.values) for a in self.axes)

    @property
    def n_samples(self) -> int:
        """Monte Carlo samples per grid point (1 without Monte Carlo)."""
        return max(1, self.monte_carlo)

    @property
    def n_runs(self) -> int:
        """Number of runs: points x samples x controllers."""
        return self.n_points * self.n_samples * len(self.controllers)

    def scenario_columns(self) -> tuple[str, ...]:
        """The CSV's scenario columns, after ``run``."""
        mc = ("sample", ERROR_BOUND) if self.monte_carlo else ()
        return ("controller", *mc, *_SCENARIO_SETTINGS, *_PLANT_AXES, *_MODEL_ERROR_AXES)

    def columns(self) -> tuple[str, ...]:
        """All CSV columns, in order."""
        return ("run", *self.scenario_columns(), *OUTCOME_COLUMNS)


# -- the runs ---------------------------------------------------------------------

@dataclass(frozen=True)
class PlannedRun:
    """One run of a sweep: its index, its scenario and its scenario columns' values."""

    index: int
    scenario: Scenario
    settings: tuple


def monte_carlo_draws(spec: SweepSpec) -> np.ndarray:
    """Relative model errors of every sample, shape (points, samples, 5) [1].

    Column order :data:`furuta_model.UNCERTAIN_PARAMETERS`.  Drawn at once
    from ``default_rng(seed)`` in run order: uniform in [-1, 1) scaled by the
    point's bound E, i.e. uniform in [-E, E).  Empty without Monte Carlo.
    """
    if not spec.monte_carlo:
        return np.zeros((spec.n_points, 0, len(UNCERTAIN_PARAMETERS)))
    rng = np.random.default_rng(spec.seed)
    unit = rng.uniform(-1.0, 1.0, size=(spec.n_points, spec.monte_carlo,
                                        len(UNCERTAIN_PARAMETERS)))
    return unit * _bounds(spec)[:, None, None]


def _points(spec: SweepSpec):
    names = [a.name for a in spec.axes]
    for values in itertools.product(*(a.values for a in spec.axes)):
        yield dict(zip(names, values))


def _bounds(spec: SweepSpec) -> np.ndarray:
    return np.array([p.get(ERROR_BOUND, spec.param_error_max) for p in _points(spec)])


def scenario_values(scenario: Scenario) -> dict:
    """The resolved scenario as flat columns (controller, settings, plant, model errors)."""
    values = {"controller": scenario.controller.value}
    errors = dict(scenario.model_errors)
    for key in _SCENARIO_SETTINGS:
        if key in _STATE_SETTINGS:
            values[key] = getattr(scenario.initial_state, key[:-2])
        elif key in gain_names():
            values[key] = getattr(scenario.gains, key)
        else:
            values[key] = getattr(scenario, key)
    for name in parameter_names():
        values[PLANT_PREFIX + name] = getattr(scenario.plant, name)
    for name in UNCERTAIN_PARAMETERS:
        values[MODEL_ERROR_PREFIX + name] = float(errors.get(name, scenario.param_error))
    return values


def _describe(point: dict) -> str:
    return ", ".join(f"{k}={v:g}" for k, v in point.items() if k != ERROR_BOUND) or "base"


def plan_runs(spec: SweepSpec) -> list[PlannedRun]:
    """Every run of ``spec`` in run order, with validated scenarios.

    Raises
    ------
    SweepSpecError
        If a grid point gives an invalid scenario (the message names the point).
    """
    draws = monte_carlo_draws(spec)
    columns = spec.scenario_columns()
    runs = []
    for p, point in enumerate(_points(spec)):
        overrides, plant, model_errors = {}, {}, {}
        for name, value in point.items():
            if name.startswith(PLANT_PREFIX):
                plant[name[len(PLANT_PREFIX):]] = value
            elif name.startswith(MODEL_ERROR_PREFIX):
                model_errors[name[len(MODEL_ERROR_PREFIX):]] = value
            elif name != ERROR_BOUND:
                overrides[name] = value
        if spec.t_end is not None:
            overrides["t_end"] = spec.t_end
        try:
            base = make_scenario(spec.preset, plant=plant, **overrides)
            if model_errors:
                base = replace(base, model_errors=tuple(model_errors.items()))
        except ScenarioError as exc:
            raise SweepSpecError(f"grid point {_describe(point)}: {exc}") from None
        bound = point.get(ERROR_BOUND, spec.param_error_max)
        for k in range(spec.n_samples):
            sampled = base
            extra = {}
            if spec.monte_carlo:
                errors = tuple(zip(UNCERTAIN_PARAMETERS, map(float, draws[p, k])))
                sampled = replace(base, model_errors=errors)
                extra = {"sample": k, ERROR_BOUND: float(bound)}
            for controller in spec.controllers:
                scenario = with_controller(sampled, controller)
                values = {**scenario_values(scenario), **extra}
                runs.append(PlannedRun(len(runs), scenario, tuple(values[c] for c in columns)))
    return runs


def stabilized(result: RunResult, window: float = STABILIZED_WINDOW,
               band: float = SETTLING_BAND) -> bool:
    """True when the run did not diverge and |theta2| < ``band`` [rad] in the final ``window`` [s]."""
    if result.diverged:
        return False
    t = result.frame["time"].to_numpy()
    theta2 = result.frame["theta2"].to_numpy()
    last = t >= t[-1] - window - _TIME_SLACK
    return bool(np.all(np.abs(theta2[last]) < band))


def run_outcome(scenario: Scenario, plant) -> dict:
    """Run ``scenario`` on a (reused) plant driver and return its outcome columns.

    The plant is reset first (``fmi2Reset``), so any driver that has served
    earlier runs, or none, gives the result of a fresh instance.
    """
    plant.reset()
    result = run_closed_loop(scenario, plant)
    metrics = compute_metrics(result.frame, scenario.theta1_ref, result.diverged)
    return {"stabilized": stabilized(result), "diverged_at": result.diverged_at, **metrics}


# -- per-process FMU instances ------------------------------------------------------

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
    """Free every cached FMU instance of this process; returns how many."""
    with _PLANTS_LOCK:
        plants = list(_PLANTS.values())
        _PLANTS.clear()
    for plant in plants:
        plant.close()
    return len(plants)


atexit.register(release_plants)


def run_batch(batch: list, fmu: bytes, digest: str) -> list:
    """Run ``[(index, scenario), ...]`` on this thread's FMU instance (the Dask task).

    Returns
    -------
    list of (index, outcome dict or None, error message)
        A run the plant failed (:class:`cosim.plant.PlantError`) has no outcome
        and a message; the instance is then replaced for the next run.
    """
    out = []
    for index, scenario in batch:
        try:
            plant = cached_plant(digest, fmu)
            out.append((index, run_outcome(scenario, plant), ""))
        except PlantError as exc:
            _drop_plant(digest)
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


class InlineExecutor:
    """Runs the batches in this process, one after the other, without Dask."""

    workers = 0
    description = "in this process"

    def run(self, batches: list, fmu_bytes: bytes):
        """Yield ``(batch, results, "")`` per batch, in order."""
        digest = fmu_digest(fmu_bytes)
        try:
            for batch in batches:
                yield batch, run_batch(batch, fmu_bytes, digest), ""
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
                with dask.config.set(_LOCAL_CLUSTER_CONFIG):
                    self._cluster = LocalCluster(n_workers=n, threads_per_worker=1,
                                                 processes=True, dashboard_address=":0",
                                                 silence_logs=logging.ERROR)
                self.client = Client(self._cluster)
            self.client.register_plugin(FmuCachePlugin(), name=FmuCachePlugin.name)
        except (OSError, ValueError) as exc:  # TimeoutError is an OSError
            self.close()
            where = f"the Dask scheduler at {scheduler}" if scheduler else "a Dask LocalCluster"
            raise SweepError(f"cannot use {where}: {exc}") from exc
        info = self.client.scheduler_info()["workers"]
        self.workers = sum(w.get("nthreads", 1) for w in info.values())
        self.description = (f"on the Dask cluster at {scheduler}" if scheduler
                            else "on a Dask LocalCluster") \
            + f", {len(info)} workers, {self.workers} threads"

    def run(self, batches: list, fmu_bytes: bytes):
        """Yield ``(batch, results, error)`` per batch as they complete.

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
        futures = client.map(run_batch, batches, fmu=fmu, digest=digest, pure=False)
        batch_of = {f.key: b for f, b in zip(futures, batches)}
        try:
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


def _batches(runs: list[PlannedRun], workers: int) -> list[list]:
    if not runs:
        return []
    n_steps = max(r.scenario.n_steps for r in runs)
    size = max(1, min(_MAX_BATCH, int(_TARGET_TASK_SECONDS / (n_steps * _STEP_COST_ESTIMATE))))
    # At least a few tasks per worker, so that the load balances.
    size = max(1, min(size, math.ceil(len(runs) / (4 * max(1, workers)))))
    return [[(r.index, r.scenario) for r in runs[i:i + size]]
            for i in range(0, len(runs), size)]


# -- the output file ----------------------------------------------------------------

def _format(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return value
    value = float(value)
    return repr(value) if math.isfinite(value) else ""


def _row(run: PlannedRun, outcome: dict) -> list[str]:
    return [str(run.index), *map(_format, run.settings),
            *(_format(outcome[c]) for c in OUTCOME_COLUMNS)]


def _write_atomically(path: Path, header, rows) -> None:
    with atomic_open(path, newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def _same_value(planned, text: str) -> bool:
    if isinstance(planned, str):
        return planned == text
    try:
        return float(text) == float(planned)
    except ValueError:
        return False


def _check_outcome(fields: list[str]) -> bool:
    if fields[0] not in ("0", "1"):
        return False
    for text in fields[1:]:
        if text:
            try:
                float(text)
            except ValueError:
                return False
    return True


def read_finished(path: Path, spec: SweepSpec, runs: list[PlannedRun]) -> dict[int, list[str]]:
    """The finished rows of ``path`` by run index, checked against ``spec``.

    A last line without its newline (cut by a kill) is not a finished run and
    is left out.

    Raises
    ------
    SweepSpecError
        If the file's columns, or the scenario of any of its rows, differ
        from the run of the same index of ``spec``, or a row is malformed.
    """
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines.pop()
    reader = csv.reader(lines)
    header = next(reader, None)
    if header is None:
        return {}
    columns = list(spec.columns())
    fix = "the specification differs (use another --out, or --overwrite)"
    if header != columns:
        extra = sorted(set(header) - set(columns))
        missing = sorted(set(columns) - set(header))
        detail = (f"extra {', '.join(extra)}" if extra else "") + \
            ("; " if extra and missing else "") + \
            (f"missing {', '.join(missing)}" if missing else "") or "their order"
        raise SweepSpecError(f"cannot resume {path}: its columns differ ({detail}); {fix}")
    n_settings = len(spec.scenario_columns())
    rows: dict[int, list[str]] = {}
    for lineno, fields in enumerate(reader, start=2):
        if len(fields) != len(columns):
            raise SweepSpecError(f"cannot resume {path}: line {lineno} has {len(fields)} "
                                 f"fields, expected {len(columns)}")
        try:
            index = int(fields[0])
        except ValueError:
            raise SweepSpecError(f"cannot resume {path}: line {lineno}: run "
                                 f"{fields[0]!r} is not a run index") from None
        if not 0 <= index < len(runs):
            raise SweepSpecError(f"cannot resume {path}: it has run {index}, this sweep has "
                                 f"runs 0..{len(runs) - 1}; {fix}")
        planned = runs[index].settings
        for name, value, text in zip(columns[1:], planned, fields[1:1 + n_settings]):
            if not _same_value(value, text):
                raise SweepSpecError(f"cannot resume {path}: run {index} has {name} = {text}, "
                                     f"this sweep gives {_format(value)}; {fix}")
        if not _check_outcome(fields[1 + n_settings:]):
            raise SweepSpecError(f"cannot resume {path}: line {lineno} has a malformed outcome")
        if index in rows and rows[index] != fields:
            raise SweepSpecError(f"cannot resume {path}: run {index} appears twice, differently")
        rows[index] = fields
    return rows


# -- the sweep ----------------------------------------------------------------------

@dataclass
class SweepSummary:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    path : Path
    total : int
        Runs of the specification.
    skipped : int
        Runs already in the file (``resume``).
    done : int
        Runs finished now.
    stabilized : int
        Of those, the stabilised ones.
    failed : list of (int, str)
        Runs that failed (plant error, lost workers): not in the file.
    wall_time : float
        Wall time of the runs [s], cluster start-up excluded.
    """

    path: Path
    total: int
    skipped: int = 0
    done: int = 0
    stabilized: int = 0
    failed: list = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def complete(self) -> bool:
        """True when every run of the specification is in the file."""
        return self.skipped + self.done == self.total


def run_sweep(spec: SweepSpec, out: Path, fmu: Path, executor, *, resume: bool = False,
              overwrite: bool = False, progress: bool = True,
              label: str = "sweep") -> SweepSummary:
    """Run ``spec`` with ``executor`` (:func:`open_executor`) and write the CSV ``out``.

    Parameters
    ----------
    spec : SweepSpec
    out : Path
        Output CSV.
    fmu : Path
        The plant FMU.
    executor : InlineExecutor or DaskExecutor
    resume : bool
        Keep the runs already in ``out`` (checked against ``spec``), run the others.
    overwrite : bool
        Replace an existing ``out`` (otherwise an existing file needs ``resume``).
    progress : bool
        Show a progress bar on stderr.
    label : str
        Text of the progress bar.

    Raises
    ------
    SweepSpecError
        On an invalid specification or a file that cannot be resumed (nothing
        is written then).
    cosim.results.ResultFileError
        If ``out`` cannot be written.
    """
    out = check_writable(Path(out))
    fmu = Path(fmu)
    if not fmu.is_file():
        raise SweepSpecError(f"FMU not found: {fmu} (build it with 'make fmu')")
    runs = plan_runs(spec)
    exists = out.is_file() and out.stat().st_size > 0
    if exists and not (resume or overwrite):
        raise SweepSpecError(f"{out} exists: pass --resume to continue it or --overwrite "
                             f"to replace it")
    finished = read_finished(out, spec, runs) if exists and resume else {}
    header = spec.columns()
    _write_atomically(out, header, [finished[i] for i in sorted(finished)])
    todo = [r for r in runs if r.index not in finished]
    summary = SweepSummary(out, len(runs), skipped=len(finished))
    fmu_bytes = fmu.read_bytes()
    by_index = {r.index: r for r in todo}
    t0 = time.perf_counter()
    results = executor.run(_batches(todo, executor.workers), fmu_bytes) if todo else iter(())
    bar = Progress(len(todo), label, enabled=progress)
    try:
        with open(out, "a", newline="", encoding="utf-8") as f:
            writer = csv.writer(f, lineterminator="\n")
            last_sync = time.monotonic()
            for batch, batch_results, error in results:
                if batch_results is None:
                    summary.failed.extend((index, error) for index, _ in batch)
                    bar.update(len(batch))
                    continue
                n_stable = 0
                for index, outcome, message in batch_results:
                    if outcome is None:
                        summary.failed.append((index, message))
                        continue
                    row = _row(by_index[index], outcome)
                    writer.writerow(row)
                    finished[index] = row
                    summary.done += 1
                    n_stable += outcome["stabilized"]
                f.flush()
                if time.monotonic() - last_sync > FSYNC_INTERVAL:
                    os.fsync(f.fileno())
                    last_sync = time.monotonic()
                summary.stabilized += n_stable
                bar.update(len(batch), stabilized=n_stable)
            f.flush()
            os.fsync(f.fileno())
    finally:
        bar.close()
        if hasattr(results, "close"):
            results.close()  # cancels what is still queued on an interruption
        summary.wall_time = time.perf_counter() - t0
        # Sorted by run index; atomic, so the appended file stays if this fails.
        _write_atomically(out, header, [finished[i] for i in sorted(finished)])
    summary.failed.sort()
    return summary
