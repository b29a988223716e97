"""The swing-up preset's robustness study: model-error draws x initial angles near hanging.

A sweep (:mod:`cosim.studies.sweep`) of the preset ``swingup``
(:data:`cosim.config.SWINGUP_PRESET`: 15 s, tau_max = 0.3 N.m, Coulomb
friction, 2048-count encoders) through the plant FMU: its grid is theta2(0)
over :data:`INITIAL_ANGLES`, its Monte Carlo draws the controller's model
(independent relative errors of m2 l1 l2 I1 I2, uniform in [-0.15, 0.15),
``numpy.random.default_rng(seed)``), the same draws from every angle
(``common_draws``: the angles are compared on the same models).  The sweep's
executor runs it, in this process or on Dask (``--workers``); each run is
scored by :func:`study_outcome`: a success by the criterion
|wrap(theta2)| < :data:`SUCCESS_ANGLE` over the last :data:`SUCCESS_HOLD`
(:func:`success`), its first catch time and peak torque.  One CSV row per
run (:data:`COLUMNS`) and a summary line::

    python -m cosim.studies.swingup_study --draws 20 --seed 2024 \\
        --out results/swingup_study.csv

Exit status 0 when the study ran (whatever its success rate), 1 if a run
or the Dask cluster failed (nothing is written then), 2 on bad input or a
missing FMU.  No timing enters the
figures: the same seed gives the same file, whatever the workers.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from furuta_model import TIME_TOLERANCE, UNCERTAIN_PARAMETERS

from controllers import SWINGUP, wrap_angle
from controllers.swingup import BALANCE

from ..distribution import one_line_for_missing_extras
from ..plant import FmuNotBuiltError, plant_fmu
from ..results import write_rows
from .sweep import (
    MODEL_ERROR_PREFIX,
    SweepError,
    SweepSpecError,
    batches,
    build_spec,
    open_executor,
    plan_runs,
)

#: theta2(0) of the study [rad]: hanging, and up to 0.1 rad either side, at rest.
INITIAL_ANGLES = tuple(math.pi + d for d in (-0.1, -0.05, 0.0, 0.05, 0.1))
#: The study's default seed and number of model-error draws.
DEFAULT_SEED, DEFAULT_DRAWS = 2024, 20
#: |wrap(theta2)| [rad] below which the pendulum counts as balanced.
SUCCESS_ANGLE = 0.02
#: The pendulum must stay balanced over the last this many seconds of a run [s].
SUCCESS_HOLD = 2.0
#: The outcome of a run (:func:`study_outcome`), after its draw.
OUTCOME = ("success", "catch_time", "peak_tau", "diverged")
#: The study CSV's columns.
COLUMNS = (
    "run",
    "draw",
    "theta2_0",
    *(f"{MODEL_ERROR_PREFIX}{n}" for n in UNCERTAIN_PARAMETERS),
    *OUTCOME,
)


class StudyError(RuntimeError):
    """A run of the study failed (the plant or the controller); the message names it."""


def success(columns, hold: float = SUCCESS_HOLD, angle: float = SUCCESS_ANGLE) -> bool:
    """True if |wrap(theta2)| < ``angle`` [rad] at every row of the last ``hold`` [s].

    ``columns``: a run's ``{name: array}`` (:meth:`cosim.RunResult.columns`)
    or its DataFrame.  A run that diverged before its end fails (its last
    row is not at the scenario's end, which the caller checks with
    ``diverged``).
    """
    t = np.asarray(columns["time"], dtype=float)
    theta2 = np.asarray(columns["theta2"], dtype=float)
    # logged times are k h in floating point, a few ulp off the grid
    last = t >= t[-1] - hold - TIME_TOLERANCE
    wrapped = np.array([wrap_angle(v) for v in theta2[last]])
    return bool(np.all(np.abs(wrapped) < angle))


def catch_time(columns) -> float:
    """The first time the swing-up handed over to its catch controller [s] (NaN: never)."""
    mode = np.asarray(columns["mode"], dtype=float)
    caught = np.flatnonzero(mode == BALANCE)
    return float(np.asarray(columns["time"])[caught[0]]) if len(caught) else math.nan


def study_outcome(scenario, result) -> dict:
    """The study's score of one run (:data:`OUTCOME`): the sweep executor's ``score``."""
    columns = result.columns()
    return {
        "success": float(success(columns) and not result.diverged),
        "catch_time": catch_time(columns),
        "peak_tau": float(np.nanmax(np.abs(columns["tau"]))),
        "diverged": float(result.diverged),
    }


def study_spec(draws: int = DEFAULT_DRAWS, seed: int = DEFAULT_SEED):
    """The study as a sweep: the angles x ``draws`` common model-error draws of ``seed``."""
    return build_spec(
        {"theta2_0": INITIAL_ANGLES},
        [SWINGUP],
        preset="swingup",
        monte_carlo=draws,
        seed=seed,
        common_draws=True,
    )


def study(
    draws: int = DEFAULT_DRAWS, seed: int = DEFAULT_SEED, fmu=None, workers: int = 0
) -> list[tuple]:
    """The rows (:data:`COLUMNS`) of the study, in run order (every draw from every angle).

    ``workers``: 0 runs it in this process, N > 0 on a Dask LocalCluster of N
    workers (:func:`cosim.studies.sweep.open_executor`); the rows are the same.

    Raises
    ------
    StudyError
        If a run failed (the plant or the controller): the first failure.
    """
    spec = study_spec(draws, seed)
    runs = plan_runs(spec)
    columns = spec.scenario_columns()
    sample = columns.index("sample")
    errors = [columns.index(f"{MODEL_ERROR_PREFIX}{n}") for n in UNCERTAIN_PARAMETERS]
    fmu_bytes = Path(plant_fmu(fmu)).read_bytes()
    outcomes = {}
    with open_executor(workers) as executor:
        for batch, results, error in executor.run(
            batches(runs, executor.workers), fmu_bytes, study_outcome
        ):
            for index, outcome, message in results or [(i, None, error) for i, _ in batch]:
                if outcome is None:
                    raise StudyError(f"run {index} failed: {message}")
                outcomes[index] = outcome
    return [
        (
            r.index,
            r.settings[sample],
            r.scenario.initial_state.theta2,
            *(r.settings[i] for i in errors),
            *(outcomes[r.index][c] for c in OUTCOME),
        )
        for r in runs
    ]


def summary(rows: list[tuple], draws: int, seed: int) -> str:
    """One line: the success rate and the catch times of the successful runs."""
    ok = [r for r in rows if r[COLUMNS.index("success")] == 1.0]
    times = [r[COLUMNS.index("catch_time")] for r in ok]
    text = (
        f"swing-up study: {len(ok)} of {len(rows)} runs succeed "
        f"({100.0 * len(ok) / len(rows):.0f} %; {draws} model-error draws, seed {seed}, "
        f"x {len(INITIAL_ANGLES)} initial angles)"
    )
    if times:
        text += f"; first catch median {np.median(times):.2f} s, max {max(times):.2f} s"
    return text


@one_line_for_missing_extras
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m cosim.studies.swingup_study", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--draws",
        type=int,
        default=DEFAULT_DRAWS,
        help=f"model-error draws (default {DEFAULT_DRAWS})",
    )
    parser.add_argument(
        "--seed", type=int, default=DEFAULT_SEED, help=f"seed of the draws (default {DEFAULT_SEED})"
    )
    parser.add_argument(
        "--workers", type=int, default=0, help="Dask workers (default 0: in this process)"
    )
    parser.add_argument("--fmu", type=Path, default=None, help="plant FMU (default the project's)")
    parser.add_argument("--out", type=Path, default=Path("results") / "swingup_study.csv")
    args = parser.parse_args(argv)
    if args.draws < 1 or args.seed < 0 or args.workers < 0:
        print("error: --draws must be >= 1, --seed >= 0 and --workers >= 0", file=sys.stderr)
        return 2
    try:
        rows = study(args.draws, args.seed, args.fmu, args.workers)
    except (SweepSpecError, FmuNotBuiltError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (StudyError, SweepError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    write_rows(rows, COLUMNS, args.out)
    print(summary(rows, args.draws, args.seed))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
