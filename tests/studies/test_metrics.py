"""The metrics of a run (:mod:`cosim.studies.metrics`), ``stabilized`` and panel (f)'s d.

Oracles: closed forms of the integrals, variations and settling times of
synthetic frames (a step, a ramp, a decaying sinusoid) written in this file,
never :func:`compute_metrics` itself; for the actual disturbance of panel (f),
the accelerations of the independent golden generator (sympy's Lagrangian,
``tests/golden/generate_golden.py``), which imports nothing of the project.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from contract import SMC_COLUMNS as COLUMNS
from numpy.testing import assert_allclose

from cosim.api import simulate
from cosim.config import make_scenario
from cosim.run_rules import RunResult
from cosim.studies.compare import actual_disturbance
from cosim.studies.metrics import (
    THETA1_BAND,
    THETA2_BAND,
    compute_metrics,
    settling_theta1,
    settling_theta2,
)
from cosim.studies.sweep.execute import stabilized

H = 0.01  # communication step of the synthetic frames [s]
N = 1000  # steps: rows k = 0..N, t_end = 10 s
T_END = N * H
BAND = math.radians(1.0)  # the settling band of both angles, 1 deg [rad] (docs/usage/results.md)
# The closed forms below are sums of a few hundred doubles: rounding ~1e-16
# relative per term; 1e-12 relative leaves a wide margin and is still far
# below any wrong term (a lost row changes a sum by ~1e-3 of it).
SUM_RTOL = 1e-12


def frame(theta1=0.0, theta2=0.0, tau=0.0, n=N, h=H) -> pd.DataFrame:
    """A logged run of n + 1 rows at t_k = k h; columns given as callables of t or constants."""
    t = np.arange(n + 1) * h
    cols = {"time": t}
    for name, value in (("theta1", theta1), ("theta2", theta2), ("tau", tau)):
        cols[name] = value(t) if callable(value) else np.full(n + 1, float(value))
    for name in ("omega1", "omega2", "s", "d_hat", "kappa"):
        cols[name] = np.zeros(n + 1)
    return pd.DataFrame(cols)[list(COLUMNS)]


# -- a step --------------------------------------------------------------------------


def test_step_in_tau_and_theta2():
    """tau = U from t = 3 s, theta2 = A until 2 s then 0, theta1 = c constant."""
    U, A, c, k_tau, k_th = 0.3, 0.05, 0.2, 300, 200
    tau = lambda t: np.where(np.arange(len(t)) >= k_tau, U, 0.0)  # noqa: E731
    theta2 = lambda t: np.where(np.arange(len(t)) <= k_th, A, 0.0)  # noqa: E731
    m = compute_metrics(frame(theta1=c, theta2=theta2, tau=tau), theta1_ref=0.05)
    # Zero-order hold: tau_k applies over [t_k, t_k+1) for k < N.
    assert_allclose(m["int_tau2"], U**2 * (N - k_tau) * H, rtol=SUM_RTOL)
    assert m["tv_tau"] == pytest.approx(U, rel=SUM_RTOL)
    assert_allclose(m["iae_theta1"], (c - 0.05) * T_END, rtol=SUM_RTOL)
    # |theta2| = A up to t_200 = 2 s, 0 from t_201: the trapezoid of the one
    # falling cell is A h / 2.
    assert_allclose(m["iae_theta2"], A * k_th * H + A * H / 2, rtol=SUM_RTOL)
    assert m["settling_theta2"] == pytest.approx((k_th + 1) * H, abs=1e-12)
    assert m["final_theta1"] == c


def test_always_inside_the_band_settles_at_the_first_row():
    assert settling_theta2(frame(theta2=0.5 * BAND)) == 0.0


def test_a_last_row_outside_the_band_never_settles():
    theta2 = lambda t: np.where(np.arange(len(t)) == N, 2 * BAND, 0.0)  # noqa: E731
    assert compute_metrics(frame(theta2=theta2))["settling_theta2"] is None
    # The band is open: |theta2| = band exactly is outside.
    theta2 = lambda t: np.where(np.arange(len(t)) >= N - 5, BAND, 0.0)  # noqa: E731
    assert settling_theta2(frame(theta2=theta2)) is None


def test_a_negative_excursion_counts_like_a_positive_one():
    theta2 = lambda t: np.where(np.arange(len(t)) == 700, -2 * BAND, 0.0)  # noqa: E731
    assert settling_theta2(frame(theta2=theta2)) == pytest.approx(7.01, abs=1e-12)


def test_a_full_circle_run_settles_upright_a_turn_away_with_wrap():
    """theta2 from pi to 2 pi (upright a turn on), inside the band from row 300 on."""
    theta2 = lambda t: np.where(np.arange(len(t)) < 300, np.pi, 2 * np.pi + BAND / 2)  # noqa: E731
    assert settling_theta2(frame(theta2=theta2)) is None
    assert settling_theta2(frame(theta2=theta2), wrap=True) == pytest.approx(3.0, abs=1e-12)
    m = compute_metrics(frame(theta2=theta2), wrap=True)
    assert m["settling_theta2"] == pytest.approx(3.0, abs=1e-12)
    # compute_metrics, like settling_theta2, wraps only when asked to
    assert compute_metrics(frame(theta2=theta2))["settling_theta2"] is None
    # the integral stays on theta2 as logged
    assert m["iae_theta2"] == compute_metrics(frame(theta2=theta2))["iae_theta2"]


def test_the_bands_are_one_degree():
    assert THETA2_BAND == BAND and THETA1_BAND == BAND


# -- theta1: its error from theta1_ref ---------------------------------------------------


def test_theta1_settles_around_its_reference_not_around_zero():
    """theta1 = ref + 3 band until row 400, then ref + band / 2; theta2 = 0 throughout."""
    ref = 0.3

    def theta1(t):
        return np.where(np.arange(len(t)) <= 400, ref + 3 * BAND, ref + BAND / 2)

    m = compute_metrics(frame(theta1=theta1), theta1_ref=ref)
    assert m["settling_theta1"] == pytest.approx(401 * H, abs=1e-12)
    assert m["settling_theta2"] == 0.0  # the pendulum never left its band
    # Around zero instead of the reference it never settles (0.3 rad >> 1 deg).
    assert settling_theta1(frame(theta1=theta1)) is None


def test_theta1_below_its_reference_counts_like_above_and_the_band_is_open():
    theta1 = lambda t: np.where(np.arange(len(t)) == 650, -0.2 - 1.5 * BAND, -0.2)  # noqa: E731
    assert settling_theta1(frame(theta1=theta1), theta1_ref=-0.2) == pytest.approx(6.51, abs=1e-12)
    theta1 = lambda t: np.where(np.arange(len(t)) >= N - 3, BAND, 0.0)  # noqa: E731
    assert settling_theta1(frame(theta1=theta1)) is None


def test_a_steady_state_error_wider_than_the_band_never_settles():
    """A base that stops 4 deg off (SMC with sat in the demo scenario) is not settled."""
    theta1 = lambda t: -math.radians(4.0) * (1 - np.exp(-t))  # noqa: E731
    m = compute_metrics(frame(theta1=theta1))
    assert m["settling_theta1"] is None and m["settling_theta2"] == 0.0


# -- a ramp --------------------------------------------------------------------------


def test_ramp():
    """theta1 = c t, theta2 = B (1 - t / T), tau = b t."""
    c, B, b, ref = 0.02, 0.1, 0.05, 0.1
    m = compute_metrics(
        frame(theta1=lambda t: c * t, theta2=lambda t: B * (1 - t / T_END), tau=lambda t: b * t),
        theta1_ref=ref,
    )
    # |c t - ref| is piecewise linear with its kink at t = ref / c = 5 s, a
    # grid point, so the trapezoid rule is exact: two triangles.
    t0 = ref / c
    assert_allclose(m["iae_theta1"], c * t0**2 / 2 + c * (T_END - t0) ** 2 / 2, rtol=SUM_RTOL)
    assert_allclose(m["iae_theta2"], B * T_END / 2, rtol=SUM_RTOL)
    # h sum_{k<N} (b k h)^2 = b^2 h^3 (N - 1) N (2N - 1) / 6.
    assert_allclose(m["int_tau2"], b**2 * H**3 * (N - 1) * N * (2 * N - 1) / 6, rtol=SUM_RTOL)
    assert_allclose(m["tv_tau"], b * T_END, rtol=SUM_RTOL)
    assert_allclose(m["final_theta1"], c * T_END, rtol=SUM_RTOL)
    # B (1 - t_k / T) < band from the first k with t_k > T (1 - band / B).
    k_settle = math.floor(T_END * (1 - BAND / B) / H) + 1
    assert m["settling_theta2"] == pytest.approx(k_settle * H, abs=1e-12)
    # |c t - ref| < band from the first t_k > (ref - band) / c, to the end if
    # (c T - ref) < band; here c T - ref = 0.1 rad > band: theta1 leaves it again.
    assert m["settling_theta1"] is None
    k_in = math.floor((ref + BAND) / c / H)  # last row inside the band on the way up
    short = frame(theta1=lambda t: c * t, n=k_in)
    assert settling_theta1(short, theta1_ref=ref) == pytest.approx(
        (math.floor((ref - BAND) / c / H) + 1) * H, abs=1e-12
    )


def test_total_variation_adds_every_reversal():
    """tau alternating +-U (chattering): every one of the N jumps is 2 U."""
    U = 0.7
    tau = lambda t: U * (-1.0) ** np.arange(len(t))  # noqa: E731
    m = compute_metrics(frame(tau=tau))
    assert_allclose(m["tv_tau"], 2 * U * N, rtol=SUM_RTOL)
    assert_allclose(m["int_tau2"], U**2 * T_END, rtol=SUM_RTOL)


# -- a decaying sinusoid ---------------------------------------------------------------

A_SIN, DECAY, OMEGA = 0.1, 0.5, 2 * math.pi  # [rad], [1/s], [rad/s]: peaks every 0.5 s


def decaying_sinusoid(t):
    return A_SIN * np.exp(-DECAY * t) * np.cos(OMEGA * t)


def iae_of_decaying_sinusoid(T: float) -> float:
    """Integral of |A e^(-a t) cos(w t)| over [0, T], in closed form over each half period.

    A primitive of e^(-a t) cos(w t) is e^(-a t) (w sin(w t) - a cos(w t)) / (a^2 + w^2).
    """

    def primitive(t):
        return (
            A_SIN
            * math.exp(-DECAY * t)
            * (OMEGA * math.sin(OMEGA * t) - DECAY * math.cos(OMEGA * t))
            / (DECAY**2 + OMEGA**2)
        )

    zeros = [(j + 0.5) * math.pi / OMEGA for j in range(int(T * OMEGA / math.pi) + 1)]
    edges = [0.0] + [z for z in zeros if z < T] + [T]
    return sum(abs(primitive(b) - primitive(a)) for a, b in zip(edges, edges[1:]))


def test_decaying_sinusoid():
    m = compute_metrics(frame(theta2=decaying_sinusoid))
    # Trapezoid error: at most (h^2 / 12) int |f''| dt on the smooth parts plus,
    # in each cell holding a zero z_j of cos (a kink of |f|), h^2 |f'(z_j)| / 2;
    # |f''| <= A (a + w)^2 e^(-a t) and |f'(z_j)| <= A (a + w) e^(-a z_j).
    zeros = (np.arange(20) + 0.5) * math.pi / OMEGA
    bound = (
        H**2 / 12 * A_SIN * (DECAY + OMEGA) ** 2 / DECAY
        + H**2 / 2 * A_SIN * (DECAY + OMEGA) * np.exp(-DECAY * zeros).sum()
    )
    exact = iae_of_decaying_sinusoid(T_END)
    assert abs(m["iae_theta2"] - exact) <= bound
    assert bound < A_SIN * H  # tighter than the area of one lost cell
    # Settling: the envelope A e^(-a t) falls below the band at t* = ln(A / band) / a;
    # the last excursion is within a half period (a peak of |cos|) before t*.
    t_star = math.log(A_SIN / BAND) / DECAY
    ts = m["settling_theta2"]
    assert t_star - math.pi / OMEGA < ts <= t_star + H
    t = np.arange(N + 1) * H
    theta2 = decaying_sinusoid(t)
    k = round(ts / H)
    assert np.all(np.abs(theta2[k:]) < BAND) and abs(theta2[k - 1]) >= BAND


# -- diverged runs ---------------------------------------------------------------------


def test_a_diverged_run_integrates_only_the_rows_with_a_torque():
    """The divergence row (outputs, no torque) and a discarded step's row (nothing)."""
    c, U = 0.3, 0.2
    f = frame(theta1=c, theta2=0.0, tau=U, n=50)
    f.loc[50, ["tau", "s", "d_hat", "kappa"]] = np.nan  # |theta2| > pi/2 row
    f.loc[50, "theta1"] = 5.0
    m = compute_metrics(f, diverged=True)
    assert m["settling_theta2"] is None and m["settling_theta1"] is None
    assert_allclose(m["iae_theta1"], c * 49 * H, rtol=SUM_RTOL)
    # Over [t_0, t_49], the span of the rows with a torque: 49 held torques.
    assert_allclose(m["int_tau2"], U**2 * 49 * H, rtol=SUM_RTOL)
    assert m["final_theta1"] == 5.0
    f.loc[50, ["theta1", "theta2", "omega1", "omega2"]] = np.nan  # discarded step
    assert compute_metrics(f, diverged=True)["final_theta1"] == c


# -- stabilized: |theta2| < 1 deg during the last second -------------------------------


def _result(theta2, diverged_at=None):
    return RunResult(frame(theta2=theta2), diverged_at, "x" if diverged_at else "", COLUMNS)


@pytest.mark.parametrize(
    "k_out,expected",
    [
        (None, True),
        (N - 101, True),  # t = 8.99 s: before the last second
        (N - 99, False),  # t = 9.01 s: inside it
        (N - 100, False),  # t = 9.00 s: its first instant belongs to it
        (N, False),  # the very last row
    ],
)
def test_stabilized_looks_at_the_last_second(k_out, expected):
    theta2 = lambda t: np.where(np.arange(len(t)) == k_out, -1.5 * BAND, 0.5 * BAND)  # noqa: E731
    assert stabilized(_result(theta2)) is expected


def test_a_diverged_run_is_never_stabilized():
    assert stabilized(_result(0.0, diverged_at=T_END)) is False


# -- the actual disturbance of panel (f) ------------------------------------------------


def test_actual_disturbance_is_the_true_rate_of_s_minus_the_model_prediction(golden_equations):
    """d = s'_plant - (M_s u + f_s + sdot_r) at the logged state and torque.

    Independently: s' along the true plant is alpha_a a1 + lambda_a w1 +
    alpha_u a2 + lambda_u w2 with the true (damped) plant's accelerations; the
    model's prediction is the same with the controller's model (no damping,
    m2 l1 l2 I1 I2 x 1.15); both from the generator's sympy derivation.
    """
    accel, _, _ = golden_equations
    scenario = make_scenario("demo", t_end=1.0, param_error=0.15)
    result = simulate(scenario, backend="python")
    got = actual_disturbance(scenario, result.frame)
    p = scenario.plant
    true = (p.m2, p.l1, p.l2, p.I1, p.I2, p.c1, p.c2, p.g)
    k = 1.15
    model = (p.m2 * k, p.l1 * k, p.l2 * k, p.I1 * k, p.I2 * k, 0.0, 0.0, p.g)
    g = scenario.params
    expected = []
    for _, _th1, th2, w1, w2, tau in result.frame[["time", *COLUMNS[1:6]]].itertuples(index=False):
        a_true = accel(th2, w1, w2, tau, *true)
        a_model = accel(th2, w1, w2, tau, *model)
        sdot_plant = (
            g.alpha_a * a_true[0] + g.lambda_a * w1 + g.alpha_u * a_true[1] + g.lambda_u * w2
        )
        sdot_model = (
            g.alpha_a * a_model[0] + g.lambda_a * w1 + g.alpha_u * a_model[1] + g.lambda_u * w2
        )
        expected.append(sdot_plant - sdot_model)
    expected = np.array(expected)
    # Two evaluation orders of the same formulas of accelerations ~10 rad/s2:
    # rounding ~1e-15 of them; 1e-10 rad/s is far below d itself (~0.1 rad/s).
    assert_allclose(got, expected, rtol=0, atol=1e-10)
    assert np.abs(expected).max() > 1e-3  # d is not trivially zero here


def test_actual_disturbance_is_nan_where_no_torque_was_computed():
    scenario = make_scenario("paper")
    result = simulate(scenario, backend="python")
    d = actual_disturbance(scenario, result.frame)
    assert result.diverged and np.isnan(d[-1]) and np.isfinite(d[:-1]).all()


def test_theta1_settles_around_zero_unless_a_reference_is_given():
    """The default reference of both settling functions is theta1 = 0 (the paper's set point)."""
    theta1 = 0.5 * BAND
    assert settling_theta1(frame(theta1=theta1)) == 0.0
    assert compute_metrics(frame(theta1=theta1))["settling_theta1"] == 0.0
    assert settling_theta1(frame(theta1=theta1), theta1_ref=1.0) is None


def test_a_diverged_run_has_no_settling_time_even_where_it_would_settle():
    f = frame(theta1=0.0, theta2=0.0, n=50)
    assert compute_metrics(f)["settling_theta1"] == 0.0
    m = compute_metrics(f, diverged=True)
    assert m["settling_theta1"] is None and m["settling_theta2"] is None
