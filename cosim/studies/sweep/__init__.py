"""``python -m cosim sweep``: parameter sweeps and Monte Carlo runs of the closed loop on Dask.

May import the master, ``cosim.studies.metrics``, controllers, furuta_model, numpy, Dask.

``distributed`` is imported only by ``plugin`` and inside the Dask executor, so
that the CLI does not load it unless a cluster is used.

One module per job, imported one way (each only from those above it):

=============  =====================================================================
``axes``       the errors; the grid axes' names, parsing ``--grid`` and ``--controllers``
``spec``       the specification: grid axes, controllers, Monte Carlo settings
``plan``       the runs in run order and the Monte Carlo draws
``cache``      the per-process FMU instances, reused run after run
``execute``    the outcome of a run; executing batches in this process or on Dask
``plugin``     the Dask worker plugin that frees the cached instances
``store``      the CSV file: rows, atomic rewrite, reading it back to resume
``progress``   the progress bar on stderr
``run``        :func:`run_sweep`, which ties them together
=============  =====================================================================

The public names are re-exported here: ``from cosim.studies.sweep import SweepSpec``.
"""

from .axes import (
    ERROR_BOUND,
    MODEL_ERROR_PREFIX,
    PLANT_PREFIX,
    GridAxis,
    SweepError,
    SweepSpecError,
    axis_names,
    parse_controllers,
    parse_grid,
)
from .cache import cached_plant, fmu_digest, release_plants
from .execute import (
    STABILIZED_WINDOW,
    DaskExecutor,
    InlineExecutor,
    batches,
    default_workers,
    open_executor,
    run_batch,
    run_outcome,
    stabilized,
    sweep_outcome,
)
from .plan import PlannedRun, monte_carlo_draws, plan_runs, scenario_values
from .progress import Progress
from .run import FSYNC_INTERVAL, SweepSummary, run_sweep
from .spec import ALL_CONTROLLERS, DEFAULT_ERROR_BOUND, OUTCOME_COLUMNS, SweepSpec, build_spec
from .store import read_finished

__all__ = [
    "ALL_CONTROLLERS",
    "DEFAULT_ERROR_BOUND",
    "ERROR_BOUND",
    "FSYNC_INTERVAL",
    "MODEL_ERROR_PREFIX",
    "OUTCOME_COLUMNS",
    "PLANT_PREFIX",
    "STABILIZED_WINDOW",
    "DaskExecutor",
    "GridAxis",
    "InlineExecutor",
    "PlannedRun",
    "Progress",
    "SweepError",
    "SweepSpec",
    "SweepSpecError",
    "SweepSummary",
    "axis_names",
    "batches",
    "build_spec",
    "cached_plant",
    "default_workers",
    "fmu_digest",
    "monte_carlo_draws",
    "open_executor",
    "parse_controllers",
    "parse_grid",
    "plan_runs",
    "read_finished",
    "release_plants",
    "run_batch",
    "run_outcome",
    "run_sweep",
    "scenario_values",
    "stabilized",
    "sweep_outcome",
]
