"""``python -m cosim report``: ``--seed``, ``--resume``, and the published gains' eigenvalues.

Oracles: the README's rule for the Monte Carlo draws (``default_rng(seed)``,
uniform in [-E, E], in run order) written out here; for ``--resume``, a
kept row is recognised by a value planted in it (a rerun would replace it);
for the eigenvalues, a linearisation by sympy of the Lagrangian written in
this file, not the report's finite differences of the project's functions.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import sympy as sp
from furuta_model import UNCERTAIN_PARAMETERS, PendulumParameters
from numpy.testing import assert_allclose

from controllers import ControllerGains
from cosim.studies.report import sliding_eigenvalues

TINY = ["--basin", "2", "--mc-samples", "3", "--mc-bounds", "0.1,0.3", "--t-end", "1"]
N_SAMPLES, BOUNDS = 3, (0.1, 0.3)


def report(out_dir, fmu, *args):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim",
            "report",
            *TINY,
            "--workers",
            "0",
            "--no-progress",
            "--fmu",
            str(fmu),
            "--out-dir",
            str(out_dir),
            *map(str, args),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    return p


def draws(seed: int) -> np.ndarray:
    """The README's draws: default_rng(seed), uniform in [-E, E], in run order.

    Run order: grid point (error bound E) slowest, then sample, then the
    parameters m2 l1 l2 I1 I2; shape (bound, sample, parameter).
    """
    unit = np.random.default_rng(seed).uniform(-1.0, 1.0, size=len(BOUNDS) * N_SAMPLES * 5)
    return unit.reshape(len(BOUNDS), N_SAMPLES, 5) * np.array(BOUNDS)[:, None, None]


@pytest.mark.slow
def test_seed_sets_the_monte_carlo_draws(plant_fmu, tmp_path):
    for seed in (4, 9):
        report(tmp_path / str(seed), plant_fmu, "--seed", seed)
        for gains in ("paper", "demo"):
            frame = pd.read_csv(tmp_path / str(seed) / "sweeps" / f"mc_{gains}.csv")
            for (bound, sample), rows in frame.groupby(["param_error_max", "sample"]):
                got = rows[[f"model_error.{n}" for n in UNCERTAIN_PARAMETERS]].to_numpy()
                want = draws(seed)[BOUNDS.index(bound), sample]
                # Read back from the CSV's shortest round-trip numbers: exact.
                assert_allclose(got, np.broadcast_to(want, got.shape), rtol=0, atol=0)
    other = pd.read_csv(tmp_path / "4" / "sweeps" / "mc_demo.csv")["model_error.m2"]
    assert not np.allclose(
        other, pd.read_csv(tmp_path / "9" / "sweeps" / "mc_demo.csv")["model_error.m2"]
    )


@pytest.mark.slow
def test_resume_keeps_the_finished_runs_and_runs_the_missing_ones(plant_fmu, tmp_path):
    out = tmp_path / "r"
    report(out, plant_fmu)
    sweeps = out / "sweeps"
    original = {p.name: p.read_text() for p in sweeps.glob("*.csv")}
    # basin_demo: drop its last two rows; points_paper: plant a value in a
    # kept row (a result column, not a scenario column).
    basin = sweeps / "basin_demo.csv"
    lines = original[basin.name].splitlines(keepends=True)
    basin.write_text("".join(lines[:-2]))
    points = pd.read_csv(sweeps / "points_paper.csv")
    planted = 123.25
    points.loc[0, "tv_tau"] = planted
    points.to_csv(sweeps / "points_paper.csv", index=False)
    report(out, plant_fmu, "--resume")
    assert basin.read_text() == original[basin.name]  # the missing runs, rerun
    assert pd.read_csv(sweeps / "points_paper.csv").loc[0, "tv_tau"] == planted  # kept
    # Without --resume everything is run again: the planted value is gone.
    report(out, plant_fmu)
    assert pd.read_csv(sweeps / "points_paper.csv").loc[0, "tv_tau"] != planted
    assert {p.name: p.read_text() for p in sweeps.glob("*.csv")} == original


def linearised_sliding_eigenvalues(plant: PendulumParameters, gains: ControllerGains):
    """Eigenvalues of the sliding dynamics at upright, by sympy from the Lagrangian.

    x = (th1, th2, w1, w2); the plant's equations d/dt dL/dq' - dL/dq = Q
    with L = T - V of the README and Q = (tau - c1 w1, -c2 w2), linearised
    symbolically at x = 0, tau = 0: x' = A x + B tau.  On the surface
    s = S x = 0 (S = [lambda_a, lambda_u, alpha_a, alpha_u]) the equivalent
    control keeps s' = S (A x + B tau) = 0: tau = -(S A x) / (S B), so the
    sliding dynamics are A - B S A / (S B), whose eigenvalue 0 is s itself.
    """
    t = sp.symbols("t")
    m2, l1, l2, I1, I2, c1, c2, g, tau = sp.symbols("m2 l1 l2 I1 I2 c1 c2 g tau")
    q1, q2 = sp.Function("q1")(t), sp.Function("q2")(t)
    d1, d2 = q1.diff(t), q2.diff(t)
    S, C = sp.sin(q2), sp.cos(q2)
    T = (
        sp.Rational(1, 2) * (I1 + m2 * l1**2 + m2 * l2**2 * S**2) * d1**2
        + m2 * l1 * l2 * C * d1 * d2
        + sp.Rational(1, 2) * (I2 + m2 * l2**2) * d2**2
    )
    L = T - m2 * g * l2 * C
    Q = (tau - c1 * d1, -c2 * d2)
    eqs = [
        sp.diff(L.diff(dq), t) - L.diff(q) - Qi for q, dq, Qi in ((q1, d1, Q[0]), (q2, d2, Q[1]))
    ]
    x1, x2, w1, w2, a1, a2 = sp.symbols("x1 x2 w1 w2 a1 a2")
    subs = [(q1.diff(t, 2), a1), (q2.diff(t, 2), a2), (d1, w1), (d2, w2), (q1, x1), (q2, x2)]
    eqs = [e.subs(subs) for e in eqs]
    acc = sp.solve(eqs, [a1, a2], dict=True)[0]
    f = sp.Matrix([w1, w2, acc[a1], acc[a2]])
    x = [x1, x2, w1, w2]
    at0 = {v: 0 for v in (*x, tau)}
    values = {
        m2: plant.m2,
        l1: plant.l1,
        l2: plant.l2,
        I1: plant.I1,
        I2: plant.I2,
        c1: plant.c1,
        c2: plant.c2,
        g: plant.g,
    }
    A = np.array(f.jacobian(x).subs(at0).subs(values).evalf(), dtype=float)
    B = np.array(f.diff(tau).subs(at0).subs(values).evalf(), dtype=float).ravel()
    s_row = np.array([gains.lambda_a, gains.lambda_u, gains.alpha_a, gains.alpha_u])
    closed = A - np.outer(B, s_row @ A) / (s_row @ B)
    ev = np.linalg.eigvals(closed)
    return np.delete(ev, np.argmin(np.abs(ev)))  # the 0 of s itself


def canonical(ev) -> np.ndarray:
    """Eigenvalues in a fixed order; the real parts of a pair are equal only to rounding."""
    ev = np.asarray(ev)
    return ev[np.lexsort((ev.imag, np.round(ev.real, 6)))]


# The README and the report print 3 decimals: half a unit of the last digit.
PRINTED_ATOL = 5e-4
# The report's central differences (step 1e-6) against exact derivatives:
# the linearisation's error, ~1e-9 (cosim.studies.report.claims.FD_STEP).
FD_ATOL = 1e-7


def test_published_gains_with_damping_are_slightly_unstable():
    """README: with the plant's damping the pair is +0.018 +- 5.879j (and -1 ... without)."""
    gains = ControllerGains()
    damped = linearised_sliding_eigenvalues(PendulumParameters(), gains)
    pair = damped[np.abs(damped.imag) > 1]
    assert_allclose(np.sort_complex(pair), [0.018 - 5.879j, 0.018 + 5.879j], atol=PRINTED_ATOL)
    assert_allclose(
        canonical(damped), canonical(sliding_eigenvalues(PendulumParameters(), gains)), atol=FD_ATOL
    )
    undamped = PendulumParameters().with_values(c1=0.0, c2=0.0)
    ev = linearised_sliding_eigenvalues(undamped, gains)
    assert_allclose(canonical(ev), canonical(sliding_eigenvalues(undamped, gains)), atol=FD_ATOL)
    assert_allclose(canonical(ev).real, [-1.0, 0.0, 0.0], atol=1e-9)


def test_demo_gains_are_stable_with_and_without_damping():
    """README: -1.12, -1.70 +- 5.28j without damping; -1.12, -1.68 +- 5.28j with it."""
    gains = ControllerGains(lambda_u=3.0)
    for plant, expected in (
        (PendulumParameters().with_values(c1=0.0, c2=0.0), [-1.70 - 5.28j, -1.70 + 5.28j, -1.12]),
        (PendulumParameters(), [-1.68 - 5.28j, -1.68 + 5.28j, -1.12]),
    ):
        ev = linearised_sliding_eigenvalues(plant, gains)
        assert_allclose(np.sort_complex(ev), np.sort_complex(expected), atol=5e-3)
        assert_allclose(canonical(ev), canonical(sliding_eigenvalues(plant, gains)), atol=FD_ATOL)
