"""The report's numbers that are not simulations, and its readings of the sweeps.

The linearised sliding dynamics and the errata's numbers are computed from the
model package and the controller; the sweep readings (point rows, basin counts,
success rates, paired comparisons, sign test, error sensitivity) come from the
sweeps' frames.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from furuta_model import UNCERTAIN_PARAMETERS, PendulumParameters, dynamics

from controllers import ControllerGains, SlidingModeController
from cosim.config import make_scenario

from ..sweep import ERROR_BOUND, SweepError
from .config import GAIN_SETS, LABELS, ReportConfig

# Central-difference step of the linearisation: truncation O(eps^2) ~ 1e-12 and
# rounding O(1e-16 |F| / eps) ~ 1e-9 in the Jacobian (|F| ~ 10).
FD_STEP = 1e-6
# |Re| of an eigenvalue below this counts as zero (marginal): 1000x the
# linearisation's error, far below the smallest real part that matters (0.018 1/s).
EIG_ZERO_TOL = 1e-6


# -- computations that are not simulations ------------------------------------------


def sliding_eigenvalues(plant: PendulumParameters, gains: ControllerGains) -> np.ndarray:
    """Eigenvalues [1/s] of the sliding dynamics of ``plant`` at the upright equilibrium.

    The closed loop under the equivalent control u_eq = -(f_s + sdot_r) / M_s
    computed from ``plant`` itself (so that s' = 0 exactly), linearised at
    x = 0 by central differences of the project's own functions, and
    restricted to the 3-dimensional plane s = 0 (s is invariant under u_eq;
    the fourth eigenvalue, 0, belongs to s itself).
    """
    ctrl = SlidingModeController(plant, gains)

    def closed_loop(x):
        _, sdot_r = ctrl.sliding_variable(x)
        m_s, f_s = ctrl.sliding_model(x)
        return np.array(dynamics(x, -(f_s + sdot_r) / m_s, plant))

    jac = np.empty((4, 4))
    for j in range(4):
        dx = np.zeros(4)
        dx[j] = FD_STEP
        jac[:, j] = (closed_loop(dx) - closed_loop(-dx)) / (2 * FD_STEP)
    s_row = np.array([gains.lambda_a, gains.lambda_u, gains.alpha_a, gains.alpha_u])
    basis = np.linalg.svd(s_row[None, :])[2][1:].T  # orthonormal basis of {x: S x = 0}
    ev = np.linalg.eigvals(basis.T @ jac @ basis)
    return ev[np.lexsort((ev.imag, ev.real))]


def paper_convention(gains: ControllerGains) -> ControllerGains:
    """The gains of the paper's surface written in this project's theta1 direction.

    The paper's theta1 is this project's -theta1, so its surface
    alpha_a theta1' + lambda_a theta1 + ... is, here, the surface with
    alpha_a and lambda_a negated; its sliding dynamics are those of the
    paper's convention.
    """
    return replace(gains, alpha_a=-gains.alpha_a, lambda_a=-gains.lambda_a)


def stability(ev: np.ndarray) -> str:
    """'stable', 'marginal' or 'unstable' from the largest real part."""
    top = float(np.max(ev.real))
    if top > EIG_ZERO_TOL:
        return "unstable"
    return "marginal" if top >= -EIG_ZERO_TOL else "stable"


def format_eigenvalues(ev: np.ndarray) -> str:
    """'-1.124, -1.700 +- 5.278j' (a complex pair once, 3 decimals, explicit + sign)."""

    def real(x):
        return "0" if abs(x) <= EIG_ZERO_TOL else f"{x:+.3f}"

    parts, used = [], set()
    for i, z in enumerate(ev):
        if i in used:
            continue
        if abs(z.imag) <= EIG_ZERO_TOL:
            parts.append(real(z.real))
            continue
        for j in range(i + 1, len(ev)):
            if j not in used and abs(ev[j] - z.conjugate()) <= 1e3 * EIG_ZERO_TOL:
                used.add(j)
                break
        pair = f"+- {abs(z.imag):.3f}j"
        parts.append(pair if abs(z.real) <= EIG_ZERO_TOL else f"{real(z.real)} {pair}")
    return ", ".join(parts)


def eigenvalue_table(config: ReportConfig) -> list[dict]:
    """Sliding-dynamics eigenvalues for both gain sets and four plant/convention cases."""
    nominal = PendulumParameters()
    conservative = nominal.with_values(c1=0.0, c2=0.0)
    rows = []
    for preset in GAIN_SETS:
        scenario = make_scenario(preset, t_end=config.t_end)
        gains = scenario.params
        cases = {
            "true plant without damping": sliding_eigenvalues(conservative, gains),
            "true plant with damping (the FMU's)": sliding_eigenvalues(nominal, gains),
            f"controller's model ({scenario.param_error:+.0%}, no damping)": sliding_eigenvalues(
                scenario.controller_model(), gains
            ),
            "paper's theta1 direction, no damping": sliding_eigenvalues(
                conservative, paper_convention(gains)
            ),
        }
        rows.append({"preset": preset, "gains": gains, "cases": cases})
    return rows


def errata_numbers() -> dict:
    """The numbers behind the errata, computed from the paper's values.

    Returns
    -------
    dict
        ``printed_mass_eigs`` (eigenvalues of Eq. 11's printed mass matrix at
        theta2 = 0 [kg.m2]), ``printed_rate`` (its linearised eigenvalue pair
        +-i w at theta2 = 0 [1/s], a hanging pendulum), ``upright_rate`` (the
        corrected model's real eigenvalue [1/s]), ``fs_bracket`` and
        ``fs_bracket_misprint`` (2 I1 + 2 l1^2 m2 [kg.m2] and the printed
        2 I1 + 2 l1^2, which adds a length^2 to an inertia), ``m_s_upright``
        (M_s of the paper's controller model at upright [rad/(s2.N.m)]).
    """
    p = PendulumParameters()
    m2, l1, l2, i1, i2, g = p.m2, p.l1, p.l2, p.I1, p.I2, p.g
    th = 0.0
    # Eq. (11)'s mass matrix typed in as printed.
    printed = np.array(
        [
            [
                -i1 - l1**2 * m2 - l2**2 * m2 / 2 + 0.5 * l2**2 * m2 * math.cos(2 * th),
                l1 * l2 * m2 * math.cos(th),
            ],
            [l1 * l2 * m2 * math.cos(th), -i2 - l2**2 * m2],
        ]
    )
    gravity = m2 * g * l2  # d(rhs_2)/d(theta2) at theta2 = 0 [N.m/rad]
    printed_inv = np.linalg.inv(printed)
    corrected_inv = np.linalg.inv(-printed)
    scenario = make_scenario("paper")
    ctrl = SlidingModeController(scenario.controller_model(), scenario.params)
    m_s, _ = ctrl.sliding_model((0.0, 0.0, 0.0, 0.0))
    return {
        "printed_mass_eigs": np.linalg.eigvalsh(printed),
        "printed_rate": math.sqrt(-printed_inv[1, 1] * gravity),
        "upright_rate": math.sqrt(corrected_inv[1, 1] * gravity),
        "fs_bracket": 2 * i1 + 2 * l1**2 * m2,
        "fs_bracket_misprint": 2 * i1 + 2 * l1**2,
        "m_s_upright": m_s,
    }


# -- reading the sweeps --------------------------------------------------------------


def _rows(frame, **where):
    mask = np.ones(len(frame), dtype=bool)
    for column, value in where.items():
        mask &= (
            np.isclose(frame[column].to_numpy(), value, rtol=0, atol=1e-12)
            if isinstance(value, float)
            else (frame[column] == value).to_numpy()
        )
    return frame[mask]


def point_row(frame, controller: str, theta2_0: float) -> dict:
    """The row of a point sweep as a dict (None for empty fields)."""
    rows = _rows(frame, controller=controller, theta2_0=theta2_0)
    if len(rows) != 1:
        raise SweepError(
            f"expected one run of {controller} from theta2(0) = {theta2_0}, found {len(rows)}"
        )
    return {
        k: (None if isinstance(v, float) and math.isnan(v) else v)
        for k, v in rows.iloc[0].to_dict().items()
    }


def basin_counts(frame) -> dict[str, tuple[int, int]]:
    """(stabilised runs, grid points) per controller of a basin sweep."""
    return {
        c: (int(_rows(frame, controller=c)["stabilized"].sum()), len(_rows(frame, controller=c)))
        for c in LABELS
    }


def mc_success(frame) -> dict[tuple[str, float], tuple[int, int]]:
    """(stabilised, samples) per (controller, bound E) of a Monte Carlo sweep."""
    out = {}
    for (controller, bound), group in frame.groupby(["controller", ERROR_BOUND], sort=False):
        out[(controller, float(bound))] = (int(group["stabilized"].sum()), len(group))
    return out


def paired_fraction(frame, metric: str, better: str, worse: str) -> tuple[int, int]:
    """In how many Monte Carlo samples (both stabilised) ``better`` has the lower ``metric``.

    Samples are paired by (E, sample): the same draws for both controllers.
    An empty value (a settling time never reached) is the worst.  Returns
    (count, pairs).
    """
    key = [ERROR_BOUND, "sample"]
    a = frame[(frame["controller"] == better) & (frame["stabilized"] == 1)].set_index(key)
    b = frame[(frame["controller"] == worse) & (frame["stabilized"] == 1)].set_index(key)
    both = a.index.intersection(b.index)
    va = a.loc[both, metric].abs().fillna(np.inf).to_numpy()
    vb = b.loc[both, metric].abs().fillna(np.inf).to_numpy()
    return int(np.sum(va < vb)), len(both)


def paired_success(frame, a: str, b: str) -> tuple[int, int]:
    """Monte Carlo samples that only ``a`` stabilises, and those that only ``b`` does.

    Paired by (E, sample), over every bound: the discordant pairs of a sign test.
    """
    key = [ERROR_BOUND, "sample"]
    sa = frame[frame["controller"] == a].set_index(key)["stabilized"]
    sb = frame[frame["controller"] == b].set_index(key)["stabilized"]
    sb = sb.loc[sa.index]
    return int(((sa == 1) & (sb == 0)).sum()), int(((sa == 0) & (sb == 1)).sum())


def sign_test_significant(only_a: int, only_b: int) -> bool:
    """Whether the discordant counts differ by more than 2 standard deviations.

    Under "no difference" each discordant pair goes either way with
    probability 1/2: only_a - only_b has a standard deviation sqrt(only_a + only_b).
    """
    return abs(only_a - only_b) > 2.0 * math.sqrt(only_a + only_b)


def error_sensitivity(frame, controller: str) -> dict[str, float | None]:
    """Correlation of each parameter's normalised error e/E with success, per parameter.

    Pooled over the Monte Carlo runs of ``controller`` with E > 0; None where
    the success does not vary (all stabilised or none).  Negative: the runs
    with that parameter overestimated fail more often.
    """
    rows = frame[(frame["controller"] == controller) & (frame[ERROR_BOUND] > 0)]
    ok = rows["stabilized"].to_numpy(dtype=float)
    out = {}
    for name in UNCERTAIN_PARAMETERS:
        e = (rows[f"model_error.{name}"] / rows[ERROR_BOUND]).to_numpy()
        out[name] = float(np.corrcoef(e, ok)[0, 1]) if ok.std() > 0 and e.std() > 0 else None
    return out


def estimate_quality(scenario, frame) -> dict:
    """How well d_hat follows the actual disturbance d of s in one SMC+ANN run.

    Returns rms_d, rms_error (of d_hat - d) [rad/s], their ratio and the
    correlation coefficient of d_hat and d, over the rows with a torque.
    """
    from ..compare import actual_disturbance

    d = actual_disturbance(scenario, frame)
    d_hat = frame["d_hat"].to_numpy()
    ok = np.isfinite(d) & np.isfinite(d_hat)
    d, d_hat = d[ok], d_hat[ok]
    rms_d = float(np.sqrt(np.mean(d**2)))
    rms_e = float(np.sqrt(np.mean((d_hat - d) ** 2)))
    corr = float(np.corrcoef(d, d_hat)[0, 1]) if np.std(d_hat) > 0 else float("nan")
    return {"rms_d": rms_d, "rms_error": rms_e, "ratio": rms_e / rms_d, "corr": corr}
