"""Closed-loop runs of the master against golden results of an independent implementation.

The golden CSVs in ``tests/golden/`` come from ``tests/golden/generate_golden.py``
(run manually, committed), which imports none of the project's packages: it
derives the plant from the Lagrangian with sympy and re-implements the
controller and the master loop from the issue's specification.  Per scenario:

``<name>_rk4.csv``  its own classic RK4, 2 x 5 ms substeps per 10 ms step:
                    the project's integrator spec, so only rounding differs;
``<name>_ivp.csv``  solve_ivp DOP853 (rtol 1e-11, atol 1e-12) per 10 ms step
                    with the torque held: the exact sampled-data loop, which
                    the project misses by its RK4 truncation error (smc-sgn:
                    while no switching decision is within that error, see
                    :func:`robust_switching_rows`).

Each column is compared with ``atol = TOL * max |golden column|`` (the columns
span 0.2 rad to 30 rad/s, so one absolute tolerance would not fit all).
"""

from __future__ import annotations

import importlib.util
import math
import os
import re
from functools import cache
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from contract import SMC_COLUMNS as COLUMNS
from numpy.testing import assert_allclose, assert_array_equal

from cosim.api import simulate
from cosim.config import make_scenario

REPO_ROOT = Path(__file__).resolve().parents[2]
GOLDEN_DIR = REPO_ROOT / "tests" / "golden"
FMU_PATH = REPO_ROOT / "build" / "FurutaPendulum.fmu"


def _load_generator():
    """The golden generator as a module, for its scenario table (one source of truth)."""
    spec = importlib.util.spec_from_file_location(
        "generate_golden", GOLDEN_DIR / "generate_golden.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # module level imports only math, sys, pathlib
    return module


SCENARIOS = _load_generator().SCENARIOS

# Same integrator, same steps, different float evaluation order (sympy's
# expressions vs the project's): rounding ~1e-16 per step, amplified by the
# closed loop over 1000 steps.  Measured max deviation 2e-13 of the column peak
# (demo_smc_ann_ref, d_hat: 1.6e-12 of 8.0); 1e-11 gives 50x margin.
RK4_GOLDEN_TOL = 1e-11
# RK4 global error O(h^4) at h = 5 ms, propagated through the loop.  Measured
# max deviation (of the column peak): 1.9e-4 for demo_smc_ann_ref (d_hat
# 1.6e-3 of 8.0, tau 8.9e-5 of 0.6), <= 2.5e-5 for the others.  Halving the
# substep in the generator divides it by 14-15.6 (h^4 -> 16), so it is the
# truncation error, and the DOP853 reference itself is ~1e-9 off.  1e-3 is 5x
# the worst case, still below a lost substep (1 x 10 ms: ~16x more error).
IVP_GOLDEN_TOL = 1e-3
# Times are k * h in both implementations: equal up to rounding of k * h.
TIME_ATOL = 1e-12

#: The paper preset must diverge by this time [s]: the README's "every variant
#: diverges within 0.1 s" (each does at t = 0.1 s, |theta2| ~ 10 rad after the
#: first 0.1 s of saturated torque).
PAPER_DIVERGENCE_BY = 0.1

CONTROLLER_COLUMNS = ["tau", "s", "d_hat", "kappa"]


def _fmu_or_skip() -> Path:
    if not FMU_PATH.is_file():
        pytest.skip(f"{FMU_PATH} is missing: build it with 'make fmu'")
    return FMU_PATH


BACKENDS = ["python", pytest.param("fmu", marks=pytest.mark.slow)]


def _scenario(name: str):
    entry = SCENARIOS[name]
    return make_scenario(entry["preset"], **entry["overrides"])


def _run(name: str, backend: str) -> pd.DataFrame:
    """One run per scenario and backend, shared by the comparisons."""
    # Keyed by the mutant under test as well: under mutation testing the
    # processes of the mutants are forked from one that ran the unmutated
    # code, and a cached run of it must not stand in for the mutant's.
    return _run_once(name, backend, os.environ.get("MUTANT_UNDER_TEST", ""))


@cache
def _run_once(name: str, backend: str, _mutant: str) -> pd.DataFrame:
    fmu = _fmu_or_skip() if backend == "fmu" else None
    result = simulate(_scenario(name), fmu, backend)
    assert not result.diverged, f"{name} ({backend}) diverged: {result.reason}"
    return result.frame


def _golden(name: str, method: str) -> pd.DataFrame:
    path = GOLDEN_DIR / f"{name}_{method}.csv"
    if not path.is_file():
        pytest.fail(f"golden file {path} missing: run tests/golden/generate_golden.py")
    return pd.read_csv(path)


def _compare(
    frame: pd.DataFrame, golden: pd.DataFrame, tol: float, label: str, rows: int | None = None
) -> None:
    """Compare every column; only the first ``rows`` rows if given (tolerance from all)."""
    assert list(golden.columns) == list(COLUMNS)
    assert list(frame.columns) == list(COLUMNS)
    assert len(frame) == len(golden), f"{label}: {len(frame)} rows, golden {len(golden)}"
    assert_allclose(frame["time"], golden["time"], rtol=0, atol=TIME_ATOL, err_msg=f"{label}: time")
    for col in COLUMNS[1:]:
        ref = golden[col].to_numpy()
        atol = tol * np.abs(ref).max()  # exact comparison for an all-zero column
        assert_allclose(
            frame[col].to_numpy()[:rows],
            ref[:rows],
            rtol=0,
            atol=atol,
            err_msg=f"{label}: column {col}",
        )


def robust_switching_rows(golden: pd.DataFrame, tol: float) -> int:
    """Rows of an smc-sgn run whose switching sgn(s) a deviation of ``tol`` cannot flip.

    With sgn, a difference in s as small as the truncation tolerance flips the
    torque by 2 kappa / M_s wherever |s| is below it, and the runs part (the
    golden sets themselves do, rk4 against solve_ivp, at t = 8.43 s where
    |s| = 4.9e-6); so the comparison stops at the first row with
    |s| < tol * max |s| (demo_smc_sgn: 1.67 s).
    """
    s = np.abs(golden["s"].to_numpy())
    ambiguous = np.flatnonzero(s < tol * s.max())
    return int(ambiguous[0]) if len(ambiguous) else len(s)


# The smc-sgn comparison with solve_ivp must still cover the transient: at
# least this many rows (1 s) before the first ambiguous switching decision.
MIN_ROBUST_ROWS = 100


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_matches_independent_rk4(name, backend):
    golden = _golden(name, "rk4")
    assert len(golden) == _scenario(name).n_steps + 1
    _compare(_run(name, backend), golden, RK4_GOLDEN_TOL, f"{name} {backend} vs rk4")


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_matches_solve_ivp_to_rk4_truncation(name, backend):
    golden = _golden(name, "ivp")
    rows = None
    if _scenario(name).controller == "smc-sgn":
        rows = robust_switching_rows(golden, IVP_GOLDEN_TOL)
        assert rows >= MIN_ROBUST_ROWS, f"{name}: only {rows} rows to compare"
    _compare(_run(name, backend), golden, IVP_GOLDEN_TOL, f"{name} {backend} vs solve_ivp", rows)


def test_repeated_runs_are_identical():
    name = sorted(SCENARIOS)[0]
    first = simulate(_scenario(name), backend="python").frame
    second = simulate(_scenario(name), backend="python").frame
    assert_array_equal(first.to_numpy(), second.to_numpy())


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("controller", ["smc-ann", "smc-sat", "smc-sgn"])
def test_paper_preset_diverges_early(controller, backend):
    fmu = _fmu_or_skip() if backend == "fmu" else None
    result = simulate(make_scenario("paper", controller=controller), fmu, backend)
    assert result.diverged, "the paper preset was expected to diverge"
    assert result.diverged_at <= PAPER_DIVERGENCE_BY + TIME_ATOL
    frame = result.frame
    last = frame.iloc[-1]
    assert math.isclose(last["time"], result.diverged_at, abs_tol=TIME_ATOL)
    assert last[CONTROLLER_COLUMNS].isna().all(), last
    # Every row before the divergence row is complete.
    assert np.isfinite(frame.iloc[:-1].to_numpy()).all()
    assert len(frame) == round(result.diverged_at / 0.01) + 1


def test_the_readme_states_the_bound_of_the_paper_preset_test():
    text = (REPO_ROOT / "docs" / "model.md").read_text()
    found = re.findall(r"every variant diverges\s+within\s+([0-9.]+)\s+s", text)
    assert found, "docs/model.md no longer says within what time every variant diverges"
    assert [float(x) for x in found] == [PAPER_DIVERGENCE_BY] * len(found)
