"""``python -m cosim report``: the reproduction report, ``results/report.md`` and its figures.

The command runs every sweep it needs (:mod:`cosim.sweep`, through the FMU),
computes what is not a simulation (the linearised sliding dynamics, the
errata's numbers) and writes the report; every number in it comes from these
runs and computations.  Sweeps (CSV files in ``<out-dir>/sweeps/``):

============  ===================================================================
name          runs
============  ===================================================================
points_paper  published gains (preset ``paper``) from theta2(0) = 0.2 and 0.4 rad
points_demo   demo gains (preset ``demo``, lambda_u = 3) from the same angles
basin_paper   theta2(0) x omega2(0) grid, published gains, every controller
basin_demo    the same grid with the demo gains
mc_paper      Monte Carlo over the error bound E from theta2(0) = 0.2 rad,
              published gains
mc_demo       the same with the demo gains (the same draws: same seed and shape)
============  ===================================================================

Figures: ``report_basins.png`` (basin maps), ``report_mc.png`` (success rate
against E), ``report_compare.png`` (the panels of the paper's Fig. 3 for the
demo scenario, :func:`cosim.compare.plot`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from controllers import ControllerGains, SlidingModeController, Variant
from furuta_model import UNCERTAIN_PARAMETERS, PendulumParameters, dynamics

from cosim.config import make_scenario
from cosim.results import atomic_open, save_figure

from ..sweep import (ERROR_BOUND, GridAxis, SweepError, SweepSpec, SweepSpecError,
                    open_executor, plan_runs, run_sweep)

REPORT_NAME = "report.md"
BASIN_FIGURE = "report_basins.png"
MC_FIGURE = "report_mc.png"
COMPARE_FIGURE = "report_compare.png"
SWEEP_FOLDER = "sweeps"

#: The two gain sets of the report: preset name -> label.
GAIN_SETS = {"paper": "published gains (lambda_u = 1)", "demo": "demo gains (lambda_u = 3)"}
#: Controllers in the order of the tables, with their labels.
LABELS = {"smc-sgn": "SMC (sgn)", "smc-sat": "SMC (sat)", "smc-ann": "SMC+ANN"}
#: Initial pendulum angles of the point runs [rad]: the demo's and the paper's (~23 deg).
POINT_ANGLES = (0.2, 0.4)

# Central-difference step of the linearisation: truncation O(eps^2) ~ 1e-12 and
# rounding O(1e-16 |F| / eps) ~ 1e-9 in the Jacobian (|F| ~ 10).
FD_STEP = 1e-6
# |Re| of an eigenvalue below this counts as zero (marginal): 1000x the
# linearisation's error, far below the smallest real part that matters (0.018 1/s).
EIG_ZERO_TOL = 1e-6


@dataclass(frozen=True)
class ReportConfig:
    """Sizes of the report's sweeps; the defaults take a few minutes on 2 cores.

    Attributes
    ----------
    basin_points : int
        Points per axis of the basin maps.
    basin_theta2 : (float, float)
        Range of theta2(0) of the maps [rad].
    basin_omega2 : (float, float)
        Range of omega2(0) of the maps [rad/s].
    mc_samples : int
        Monte Carlo samples per error bound.
    mc_bounds : tuple of float
        Monte Carlo error bounds E [1].
    mc_theta2_0 : float
        Initial pendulum angle of the Monte Carlo runs [rad].
    seed : int
        Seed of the Monte Carlo draws.
    t_end : float
        Final time of every run [s].

    Raises
    ------
    SweepSpecError
        On sizes that make no report.
    """

    basin_points: int = 41
    basin_theta2: tuple[float, float] = (-0.6, 0.6)
    basin_omega2: tuple[float, float] = (-6.0, 6.0)
    mc_samples: int = 100
    mc_bounds: tuple[float, ...] = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)
    mc_theta2_0: float = 0.2
    seed: int = 1
    t_end: float = 10.0

    def __post_init__(self) -> None:
        if self.basin_points < 2:
            raise SweepSpecError(f"--basin must be >= 2, got {self.basin_points}")
        if self.mc_samples < 1:
            raise SweepSpecError(f"--mc-samples must be >= 1, got {self.mc_samples}")
        if not self.mc_bounds:
            raise SweepSpecError("--mc-bounds needs at least one bound")
        object.__setattr__(self, "mc_bounds", tuple(float(e) for e in self.mc_bounds))
        if not (math.isfinite(self.t_end) and self.t_end > 0):
            raise SweepSpecError(f"--t-end must be finite and > 0, got {self.t_end!r}")


def report_sweeps(config: ReportConfig) -> dict[str, SweepSpec]:
    """The sweeps of the report, by name (see the module docstring)."""
    n = config.basin_points
    basin_axes = (GridAxis("theta2_0", tuple(np.linspace(*config.basin_theta2, n).tolist())),
                  GridAxis("omega2_0", tuple(np.linspace(*config.basin_omega2, n).tolist())))
    specs = {}
    for preset in GAIN_SETS:
        specs[f"points_{preset}"] = SweepSpec(
            preset, axes=(GridAxis("theta2_0", POINT_ANGLES),), t_end=config.t_end)
    for preset in GAIN_SETS:
        specs[f"basin_{preset}"] = SweepSpec(preset, axes=basin_axes, t_end=config.t_end)
    for preset in GAIN_SETS:
        specs[f"mc_{preset}"] = SweepSpec(
            preset, axes=(GridAxis("theta2_0", (config.mc_theta2_0,)),
                          GridAxis(ERROR_BOUND, config.mc_bounds)),
            monte_carlo=config.mc_samples, seed=config.seed, t_end=config.t_end)
    return specs


def check_config(config: ReportConfig) -> dict[str, SweepSpec]:
    """The report's sweeps, each planned once so that a bad configuration fails early.

    Raises
    ------
    SweepSpecError
        If a sweep of ``config`` is invalid (the message says which setting).
    """
    specs = report_sweeps(config)
    for spec in specs.values():
        plan_runs(spec)
    return specs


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
        gains = scenario.gains
        cases = {
            "true plant without damping": sliding_eigenvalues(conservative, gains),
            "true plant with damping (the FMU's)": sliding_eigenvalues(nominal, gains),
            f"controller's model ({scenario.param_error:+.0%}, no damping)":
                sliding_eigenvalues(scenario.controller_model(), gains),
            "paper's theta1 direction, no damping":
                sliding_eigenvalues(conservative, paper_convention(gains)),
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
    printed = np.array([[-i1 - l1**2 * m2 - l2**2 * m2 / 2 + 0.5 * l2**2 * m2 * math.cos(2 * th),
                         l1 * l2 * m2 * math.cos(th)],
                        [l1 * l2 * m2 * math.cos(th), -i2 - l2**2 * m2]])
    gravity = m2 * g * l2  # d(rhs_2)/d(theta2) at theta2 = 0 [N.m/rad]
    printed_inv = np.linalg.inv(printed)
    corrected_inv = np.linalg.inv(-printed)
    scenario = make_scenario("paper")
    ctrl = SlidingModeController(scenario.controller_model(), scenario.gains)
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
        mask &= np.isclose(frame[column].to_numpy(), value, rtol=0, atol=1e-12) \
            if isinstance(value, float) else (frame[column] == value).to_numpy()
    return frame[mask]


def point_row(frame, controller: str, theta2_0: float) -> dict:
    """The row of a point sweep as a dict (None for empty fields)."""
    rows = _rows(frame, controller=controller, theta2_0=theta2_0)
    if len(rows) != 1:
        raise SweepError(f"expected one run of {controller} from theta2(0) = {theta2_0}, "
                         f"found {len(rows)}")
    return {k: (None if isinstance(v, float) and math.isnan(v) else v)
            for k, v in rows.iloc[0].to_dict().items()}


def basin_counts(frame) -> dict[str, tuple[int, int]]:
    """(stabilised runs, grid points) per controller of a basin sweep."""
    return {c: (int(_rows(frame, controller=c)["stabilized"].sum()),
                len(_rows(frame, controller=c))) for c in LABELS}


def mc_success(frame) -> dict[tuple[str, float], tuple[int, int]]:
    """(stabilised, samples) per (controller, bound E) of a Monte Carlo sweep."""
    out = {}
    for (controller, bound), group in frame.groupby(["controller", ERROR_BOUND], sort=False):
        out[(controller, float(bound))] = (int(group["stabilized"].sum()), len(group))
    return out


def paired_fraction(frame, metric: str, better: str, worse: str) -> tuple[int, int]:
    """In how many Monte Carlo samples (both stabilised) ``better`` has the lower ``metric``.

    Samples are paired by (E, sample): the same draws for both controllers.
    Returns (count, pairs).
    """
    key = [ERROR_BOUND, "sample"]
    a = frame[(frame["controller"] == better) & (frame["stabilized"] == 1)].set_index(key)
    b = frame[(frame["controller"] == worse) & (frame["stabilized"] == 1)].set_index(key)
    both = a.index.intersection(b.index)
    va = a.loc[both, metric].abs().to_numpy()
    vb = b.loc[both, metric].abs().to_numpy()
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


# -- figures -----------------------------------------------------------------------

def _save(fig, path: Path) -> None:
    save_figure(fig, path)


def plot_basins(basins: dict, config: ReportConfig, path: Path) -> None:
    """Basin maps: one row per gain set, one column per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    colors = ["#d9544d", "#f2c14e", "#3c9a5f"]  # diverged, survived, stabilised
    cmap = ListedColormap(colors)
    fig, axes = plt.subplots(len(basins), len(LABELS), figsize=(4.2 * len(LABELS), 3.8 * len(basins)),
                             constrained_layout=True, squeeze=False)
    for r, (preset, frame) in enumerate(basins.items()):
        for c, controller in enumerate(LABELS):
            rows = _rows(frame, controller=controller)
            grid = rows.pivot(index="omega2_0", columns="theta2_0", values="stabilized")
            diverged = rows.pivot(index="omega2_0", columns="theta2_0", values="diverged_at")
            code = np.where(grid.to_numpy() == 1, 2, np.where(diverged.isna().to_numpy(), 1, 0))
            th, om = grid.columns.to_numpy(), grid.index.to_numpy()
            dth = (th[-1] - th[0]) / (len(th) - 1) / 2
            dom = (om[-1] - om[0]) / (len(om) - 1) / 2
            ax = axes[r, c]
            ax.imshow(code, origin="lower", cmap=cmap, vmin=0, vmax=2, aspect="auto",
                      extent=(th[0] - dth, th[-1] + dth, om[0] - dom, om[-1] + dom),
                      interpolation="nearest")
            ax.plot([POINT_ANGLES[0]], [0.0], "k^", ms=6,
                    label=f"demo start ({POINT_ANGLES[0]:g} rad)")
            ax.plot([POINT_ANGLES[1]], [0.0], "ks", ms=6, mfc="none",
                    label=f"paper start ({POINT_ANGLES[1]:g} rad)")
            k, n = int((code == 2).sum()), code.size
            ax.set_title(f"{LABELS[controller]}, {GAIN_SETS[preset]}\n"
                         f"stabilised {k}/{n}", fontsize=9)
            ax.set(xlabel="theta2(0) [rad]", ylabel="omega2(0) [rad/s]")
    handles = [Patch(color=colors[2], label="stabilised"),
               Patch(color=colors[1], label="not diverged, not stabilised"),
               Patch(color=colors[0], label="diverged"),
               *axes[0, 0].get_legend_handles_labels()[0]]
    fig.legend(handles=handles, loc="outside lower center", ncol=5, fontsize=8)
    fig.suptitle(f"Basins of attraction over theta2(0) x omega2(0) "
                 f"(theta1(0) = omega1(0) = 0, {config.t_end:g} s runs)")
    _save(fig, path)


def plot_mc(success: dict, config: ReportConfig, path: Path) -> None:
    """Success rate against the Monte Carlo bound E, one panel per gain set."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = {"smc-sgn": ("tab:gray", "o"), "smc-sat": ("tab:blue", "s"),
              "smc-ann": ("tab:red", "^")}
    fig, axes = plt.subplots(1, len(success), figsize=(5.5 * len(success), 4),
                             constrained_layout=True, squeeze=False)
    for ax, (preset, table) in zip(axes[0], success.items()):
        for controller in LABELS:
            bounds = [e for (c, e) in table if c == controller]
            rate = [100.0 * table[(controller, e)][0] / table[(controller, e)][1] for e in bounds]
            color, marker = styles[controller]
            ax.plot(np.array(bounds) * 100, rate, color=color, marker=marker,
                    label=LABELS[controller])
        ax.set(title=f"{GAIN_SETS[preset]}, theta2(0) = {config.mc_theta2_0:g} rad",
               xlabel="bound E of the model errors [%]", ylabel="stabilised [%]",
               ylim=(-5, 105))
        ax.grid(alpha=0.3)
        ax.legend(loc="best")
    fig.suptitle(f"Monte Carlo: {config.mc_samples} samples per bound, m2 l1 l2 I1 I2 of the "
                 f"controller's model each off by U[-E, E] (seed {config.seed})")
    _save(fig, path)


# -- the text ---------------------------------------------------------------------

def _g(x, digits: int = 3) -> str:
    """A number with ``digits`` significant digits, '-' for None."""
    return "-" if x is None else f"{x:.{digits}g}"


def _frac(k: int, n: int) -> str:
    return f"{k}/{n} ({100.0 * k / n:.0f} %)" if n else "0/0"


def _verdict(ok: bool) -> str:
    return "holds" if ok else "does not hold"


def _lower(a, b) -> bool:
    """a < b for metrics where None (never settled) is worst."""
    if a is None:
        return False
    return b is None or a < b


def metrics_block(rows: dict) -> str:
    """The demo comparison's metrics table, as :func:`cosim.compare.format_table` prints it."""
    from ..compare import format_table

    metrics = {c: {**{k: rows[c][k] for k in ("settling_time", "iae_theta1", "iae_theta2",
                                              "int_tau2", "tv_tau", "final_theta1")},
                   "diverged_at": rows[c]["diverged_at"], "theta1_ref": rows[c]["theta1_ref"]}
               for c in LABELS}
    return format_table(metrics)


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


def _claims(points: dict, mc: dict, estimate: dict, basins: dict, success: dict,
            config: ReportConfig) -> list[str]:
    demo = {c: point_row(points["demo"], c, POINT_ANGLES[0]) for c in LABELS}
    paper_04 = {c: point_row(points["paper"], c, POINT_ANGLES[1]) for c in LABELS}
    paper_02 = {c: point_row(points["paper"], c, POINT_ANGLES[0]) for c in LABELS}
    sgn, sat, ann = demo["smc-sgn"], demo["smc-sat"], demo["smc-ann"]
    mc_demo = mc["demo"]
    e_max = max(config.mc_bounds)

    def paired(metric, baseline, what=""):
        k, n = paired_fraction(mc_demo, metric, "smc-ann", baseline)
        return (f"SMC+ANN has the lower {what or metric} than {LABELS[baseline]} in "
                f"{_frac(k, n)} of the Monte Carlo samples (demo gains, E up to {e_max:.0%}) "
                f"where both stabilise")

    lines = ["| claim of the paper | what the runs show | verdict |", "|---|---|---|"]
    # 1. chattering
    smoothing = (f"SMC (sat) alone has less ({_g(sat['tv_tau'])} N m): the smoothing comes from "
                 f"the boundary layer sat(s/phi), not from the network"
                 if sat["tv_tau"] <= ann["tv_tau"] else
                 f"SMC+ANN has less than SMC (sat) too ({_g(sat['tv_tau'])} N m)")
    lines.append(
        f"| \"total elimination of the chattering effect\" | total variation of tau, demo "
        f"scenario: SMC (sgn) {_g(sgn['tv_tau'])} N m, SMC (sat) {_g(sat['tv_tau'])} N m, "
        f"SMC+ANN {_g(ann['tv_tau'])} N m. {paired('tv_tau', 'smc-sgn', 'total variation')}. "
        f"{smoothing}. | {_verdict(ann['tv_tau'] < sgn['tv_tau'])} against SMC (sgn), "
        f"{_verdict(ann['tv_tau'] < sat['tv_tau'])} against SMC (sat) |")
    # 2. control effort
    lines.append(
        f"| \"reduction in control effort\" | integral of tau^2, demo scenario: SMC (sgn) "
        f"{_g(sgn['int_tau2'])}, SMC (sat) {_g(sat['int_tau2'])}, SMC+ANN {_g(ann['int_tau2'])}"
        f" N^2 m^2 s. {paired('int_tau2', 'smc-sat', 'integral of tau^2')}. | "
        f"{_verdict(ann['int_tau2'] < sgn['int_tau2'])} against SMC (sgn), "
        f"{_verdict(ann['int_tau2'] < sat['int_tau2'])} against SMC (sat) |")
    # 3. settling
    lines.append(
        f"| \"better stabilization time\" | settling time (|theta2| < 1 deg for good), demo "
        f"scenario: SMC (sgn) {_g(sgn['settling_time'])} s, SMC (sat) "
        f"{_g(sat['settling_time'])} s, SMC+ANN {_g(ann['settling_time'])} s. "
        f"{paired('settling_time', 'smc-sat', 'settling time')}. | "
        f"{_verdict(_lower(ann['settling_time'], sgn['settling_time']))} against SMC (sgn), "
        f"{_verdict(_lower(ann['settling_time'], sat['settling_time']))} against SMC (sat) |")
    # 4. oscillation
    ref = ann["theta1_ref"]
    lines.append(
        f"| \"decrease in oscillations to an equilibrium point\" | IAE of theta2, demo "
        f"scenario: SMC (sgn) {_g(sgn['iae_theta2'])}, SMC (sat) {_g(sat['iae_theta2'])}, "
        f"SMC+ANN {_g(ann['iae_theta2'])} rad s; final |theta1 - ref|: "
        f"{_g(abs(sgn['final_theta1'] - ref))}, {_g(abs(sat['final_theta1'] - ref))}, "
        f"{_g(abs(ann['final_theta1'] - ref))} rad. {paired('iae_theta2', 'smc-sat', 'IAE of theta2')}; "
        f"{paired('final_theta1', 'smc-sat', 'final |theta1|')}. | "
        f"pendulum: {_verdict(ann['iae_theta2'] < min(sgn['iae_theta2'], sat['iae_theta2']))};"
        f" base: SMC+ANN "
        f"{'removes' if abs(ann['final_theta1'] - ref) < abs(sat['final_theta1'] - ref) else 'does not remove'}"
        f" the steady-state error of SMC (sat) |")
    # 5. error estimate
    lines.append(
        f"| \"the network estimates the system's error, not precisely but enough to "
        f"stabilise\" (Fig. 3(f)) | demo SMC+ANN run: RMS of the actual disturbance d of s "
        f"{_g(estimate['rms_d'])} rad/s, RMS of d_hat - d {_g(estimate['rms_error'])} "
        f"rad/s (ratio {_g(estimate['ratio'])}), correlation of d_hat and d "
        f"{_g(estimate['corr'], 2)}; the run "
        f"{'stabilises' if ann['stabilized'] else 'does not stabilise'}. | "
        f"{'holds' if ann['stabilized'] and estimate['corr'] > 0 else 'does not hold'}"
        f" with the demo gains |")
    # 6. Fig. 3 with the published numbers
    div = ", ".join(f"{LABELS[c]} at {_g(paper_04[c]['diverged_at'])} s" if paper_04[c]['diverged_at']
                    is not None else f"{LABELS[c]} does not" for c in LABELS)
    stab02 = ", ".join(f"{LABELS[c]} {'stabilises' if paper_02[c]['stabilized'] else 'does not stabilise'}"
                       for c in LABELS)
    all_div = all(paper_04[c]["diverged_at"] is not None for c in LABELS)
    basin_paper = basin_counts(basins["paper"])
    lines.append(
        f"| Fig. 3: every controller recovers from theta2(0) ~ 23 deg with the published "
        f"gains, SMC+ANN best | published gains from {POINT_ANGLES[1]:g} rad: diverged "
        f"{div}. From {POINT_ANGLES[0]:g} rad: {stab02}. Basin with the published gains: "
        + ", ".join(f"{LABELS[c]} {_frac(*basin_paper[c])}" for c in LABELS)
        + f" of the grid. | {'does not hold' if all_div else 'partly holds'}: "
        f"Fig. 3 cannot be reproduced with the paper's own numbers |")
    # 7. robustness to the 15 % error
    s_demo = success["demo"]
    only_ann, only_sat = paired_success(mc_demo, "smc-ann", "smc-sat")
    if sign_test_significant(only_ann, only_sat):
        robust = ("SMC+ANN more robust than SMC (sat)" if only_ann > only_sat
                  else "SMC+ANN less robust than SMC (sat)")
    else:
        robust = "no significant difference between SMC+ANN and SMC (sat)"
    lines.append(
        f"| robustness to parameter errors (\"15 % error in all parameters\") | Monte Carlo "
        f"with independent errors per parameter, demo gains: stabilised at E = "
        f"{e_max:.0%}: "
        + ", ".join(f"{LABELS[c]} {_frac(*s_demo[(c, e_max)])}" for c in LABELS)
        + f". Over all bounds SMC+ANN stabilises {only_ann} samples that SMC (sat) does not, "
          f"and SMC (sat) {only_sat} that SMC+ANN does not (sign test at 2 standard "
          f"deviations). | {robust} |")
    return lines


def _summary(points: dict, basins: dict, success: dict, eig: list, mc: dict,
             config: ReportConfig) -> list[str]:
    """The findings in a few sentences, each number from the sweeps."""
    paper_04 = {c: point_row(points["paper"], c, POINT_ANGLES[1]) for c in LABELS}
    demo = {c: point_row(points["demo"], c, POINT_ANGLES[0]) for c in LABELS}
    ev = {row["preset"]: row["cases"]["true plant without damping"] for row in eig}
    counts = {p: basin_counts(f) for p, f in basins.items()}
    out = []
    diverged = [r["diverged_at"] for r in paper_04.values()]
    if all(t is not None for t in diverged):
        fate = f"every variant diverges by t = {_g(max(diverged))} s"
    else:
        fate = "not every variant diverges"
    out.append(f"- **Published gains**: the linearised sliding dynamics are "
               f"{format_eigenvalues(ev['paper'])} 1/s ({stability(ev['paper'])}); from the "
               f"paper's theta2(0) = {POINT_ANGLES[1]:g} rad {fate}. Stabilised part of the "
               f"basin grid: " + ", ".join(f"{LABELS[c]} {_frac(*counts['paper'][c])}"
                                           for c in LABELS) + ".")
    ann, sat = demo["smc-ann"], demo["smc-sat"]
    ref = ann["theta1_ref"]
    out.append(f"- **Demo gains** (lambda_u = 3): {format_eigenvalues(ev['demo'])} 1/s "
               f"({stability(ev['demo'])}). From {POINT_ANGLES[0]:g} rad SMC+ANN ends with "
               f"|theta1| = {_g(abs(ann['final_theta1'] - ref))} rad where SMC (sat) keeps "
               f"{_g(abs(sat['final_theta1'] - ref))} rad, with "
               f"{_g(ann['int_tau2'] / sat['int_tau2'])} times its integral of tau^2 and a "
               f"settling time of {_g(ann['settling_time'])} s against "
               f"{_g(sat['settling_time'])} s.")
    nonzero = [e for e in config.mc_bounds if e > 0]
    if nonzero:
        e1 = min(nonzero)
        s_demo = success["demo"]
        gap = max(abs(s_demo[("smc-ann", e)][0] - s_demo[("smc-sat", e)][0])
                  for e in config.mc_bounds)
        sens = error_sensitivity(mc["demo"], "smc-ann")
        known = {k: v for k, v in sens.items() if v is not None}
        worst = max(known, key=lambda k: abs(known[k])) if known else None
        line = (f"- **Independent model errors** (demo gains, from {config.mc_theta2_0:g} rad): "
                f"at E = {e1:.0%}, the smallest non-zero bound, " + ", ".join(
                    f"{LABELS[c]} {_frac(*s_demo[(c, e1)])}" for c in LABELS)
                + f" stabilise; SMC+ANN and SMC (sat) differ by at most {gap} of "
                  f"{config.mc_samples} samples at any bound.")
        if worst is not None:
            line += (f" The error that matters most is that of {worst} (correlation of "
                     f"e/E with success {known[worst]:+.2f} for SMC+ANN).")
        out.append(line)
    return out


def render(config: ReportConfig, points: dict, basins: dict, mc: dict, eig: list,
           errata: dict, estimate: dict, summaries: dict) -> str:
    """The Markdown text of the report from the sweeps' frames and the computations."""
    success = {preset: mc_success(frame) for preset, frame in mc.items()}
    demo_rows = {c: point_row(points["demo"], c, POINT_ANGLES[0]) for c in LABELS}
    total_runs = sum(s.total for s in summaries.values())
    wall = sum(s.wall_time for s in summaries.values())
    out = []
    w = out.append
    w("# Reproduction report: Furuta pendulum, SMC and SMC+ANN\n")
    w(f"Generated by `python -m cosim report` from {total_runs} closed-loop co-simulations "
      f"through the FMU (`build/FurutaPendulum.fmu`, fmpy, 100 Hz), each {config.t_end:g} s "
      f"unless it diverged, plus the computations below; every number here comes from "
      f"them. The runs are in `{SWEEP_FOLDER}/*.csv` (one row per run, "
      f"`python -m cosim sweep` format); section 8 lists the sweeps.\n")

    w("In short:\n")
    w("\n".join(_summary(points, basins, success, eig, mc, config)) + "\n")

    w("## 1. The paper's claims against this project\n")
    w("The paper (Applied Example and the discussion of Fig. 3) compares SMC+ANN with "
      "\"the traditional SMC\" and does not say whether that one switches with sgn or sat, "
      "so both are compared. *Demo scenario*: theta2(0) = "
      f"{POINT_ANGLES[0]:g} rad, lambda_u = 3, other gains and the +15 % model error as "
      "published (`--preset demo`). *Published gains*: `--preset paper`.\n")
    w("\n".join(_claims(points, mc, estimate, basins, success, config)) + "\n")

    w("## 2. Errata of the paper and how each was verified\n")
    pe = errata["printed_mass_eigs"]
    w(f"1. **Signs of Eq. (11).** The printed mass matrix is negative definite: at "
      f"theta2 = 0 its eigenvalues are {pe[0]:.4g} and {pe[1]:.4g} kg m^2 (computed here from "
      f"the printed entries and the paper's values). With its right-hand side the "
      f"linearisation at theta2 = 0 is an oscillation, +-{errata['printed_rate']:.4g}j 1/s: "
      f"a *hanging* pendulum; the corrected (positive-definite) model has the real pair "
      f"+-{errata['upright_rate']:.4g} 1/s of an inverted one. The paper's own M_s and f_s are "
      f"those of the positive-definite model. Verified by "
      f"`tests/test_dynamics.py::test_printed_mass_matrix_is_negative_definite`, "
      f"`tests/test_dynamics.py::test_printed_eq11_is_project_model_hanging_and_corrected_is_l1_flipped`, "
      f"`tests/test_dynamics.py::test_linearised_printed_eq11_oscillates_while_project_model_is_unstable` "
      f"and the symbolic Lagrangian derivation "
      f"`tests/test_dynamics.py::test_accelerations_match_lagrangian`.")
    w(f"2. **The missing m2 in f_s.** The bracket `2 I1 + 2 l1^2 + ...` adds a length^2 to "
      f"an inertia; it must read `2 I1 + 2 l1^2 m2`: {errata['fs_bracket']:.4g} kg m^2 "
      f"against the printed {errata['fs_bracket_misprint']:.4g} for the paper's values "
      f"({100 * (errata['fs_bracket_misprint'] / errata['fs_bracket'] - 1):+.0f} %). Verified "
      f"by `tests/test_controllers.py::TestClosedForms::test_ms_fs_equal_mirrored_corrected_closed_forms` "
      f"(the corrected closed forms equal the project's numerical M_s, f_s to 1e-12) and "
      f"`tests/test_controllers.py::TestClosedForms::test_misprinted_two_l1_squared_does_not_match`.")
    w(f"3. **Eq. (12)'s inverse.** It prints `u = -M_s [...]`; Eqs. (6) and (8) have "
      f"`-M_s^-1 [...]`. At upright the controller's M_s is {errata['m_s_upright']:.4g} "
      f"rad/(N m s), so the printed law would apply {errata['m_s_upright'] ** 2:.4g} times "
      f"the torque that makes s' = -kappa sat(s/phi). Verified by "
      f"`tests/test_controllers.py::test_control_law_imposes_sliding_dynamics_on_its_model` "
      f"(with the inverse, s' = -(d_hat + kappa sw(s)) holds to 1e-11 on the model).")
    paper_case = "paper's theta1 direction, no damping"
    ev_paper = eig[0]["cases"][paper_case]
    w(f"4. **Direction of theta1.** The closed forms have the coupling `-m2 l1 l2 cos(theta2)`: "
      f"the paper's positive theta1 (and tau) is this project's negative one (mapping "
      f"theta1 -> -theta1, tau -> -tau, or l1 -> -l1). In the paper's direction the "
      f"published gains give the sliding dynamics {format_eigenvalues(ev_paper)} 1/s "
      f"({stability(ev_paper)}, section 3): the published gains cannot work there, they do "
      f"in this project's direction. Verified by "
      f"`tests/test_controllers.py::TestClosedForms::test_ms_fs_equal_mirrored_corrected_closed_forms`, "
      f"`tests/test_controllers.py::TestClosedForms::test_unmirrored_closed_forms_do_not_match` "
      f"and `tests/test_dynamics.py::test_printed_mass_matrix_is_minus_project_mass_with_l1_flipped`.\n")

    w("## 3. Linearised sliding dynamics at upright\n")
    w("Eigenvalues [1/s] of the closed loop under the equivalent control "
      "u_eq = -(f_s + sdot_r) / M_s (s' = 0) of the plant itself, linearised at x = 0 by "
      "central differences and restricted to the plane s = 0 (computed by "
      "`cosim.report.sliding_eigenvalues`). The paper's direction is the surface with "
      "alpha_a, lambda_a negated.\n")
    cases = list(eig[0]["cases"])
    w("| gains | " + " | ".join(cases) + " |")
    w("|---|" + "---|" * len(cases))
    for row in eig:
        g = row["gains"]
        cells = [f"{format_eigenvalues(ev)} ({stability(ev)})" for ev in row["cases"].values()]
        w(f"| {row['preset']}: alpha_a {g.alpha_a:g}, alpha_u {g.alpha_u:g}, lambda_a "
          f"{g.lambda_a:g}, lambda_u {g.lambda_u:g} | " + " | ".join(cells) + " |")
    w("")

    w("## 4. Basins of attraction\n")
    n = config.basin_points
    w(f"Runs from theta2(0) in [{config.basin_theta2[0]:g}, {config.basin_theta2[1]:g}] rad x "
      f"omega2(0) in [{config.basin_omega2[0]:g}, {config.basin_omega2[1]:g}] rad/s "
      f"({n} x {n} points, theta1(0) = omega1(0) = 0), +15 % model error, {config.t_end:g} s. "
      f"*Stabilised*: not diverged and |theta2| < 1 deg during the last second.\n")
    w(f"![basins]({BASIN_FIGURE})\n")
    w("| gains | " + " | ".join(LABELS.values()) + " |")
    w("|---|" + "---|" * len(LABELS))
    for preset, frame in basins.items():
        counts = basin_counts(frame)
        w(f"| {GAIN_SETS[preset]} | " + " | ".join(_frac(*counts[c]) for c in LABELS) + " |")
    w("")

    w("## 5. Robustness: success rate against the model-error bound\n")
    w(f"Monte Carlo from theta2(0) = {config.mc_theta2_0:g} rad: each of m2 l1 l2 I1 I2 of "
      f"the controller's model gets its own relative error, uniform in [-E, E] "
      f"({config.mc_samples} samples per bound, seed {config.seed}; the same draws for every "
      f"controller and both gain sets). Stabilised runs / samples:\n")
    w(f"![monte carlo]({MC_FIGURE})\n")
    header = [f"{LABELS[c]}, {p}" for p in success for c in LABELS]
    w("| E | " + " | ".join(header) + " |")
    w("|---|" + "---|" * len(header))
    for e in config.mc_bounds:
        w(f"| {e:.0%} | " + " | ".join(_frac(*success[p][(c, e)]) for p in success
                                        for c in LABELS) + " |")
    w("")
    w("Which errors break it: the correlation of each parameter's normalised error e/E with "
      "success (runs with E > 0 pooled; negative: overestimating that parameter makes "
      "failure more likely; - where success does not vary):\n")
    w("| parameter | " + " | ".join(header) + " |")
    w("|---|" + "---|" * len(header))
    sens = {(p, c): error_sensitivity(mc[p], c) for p in success for c in LABELS}
    for name in UNCERTAIN_PARAMETERS:
        w(f"| {name} | " + " | ".join("-" if sens[(p, c)][name] is None
                                      else f"{sens[(p, c)][name]:+.2f}"
                                      for p in success for c in LABELS) + " |")
    w("")

    w("## 6. The demo comparison\n")
    w(f"`--preset demo` (theta2(0) = {POINT_ANGLES[0]:g} rad, lambda_u = 3, +15 % model "
      f"error, {config.t_end:g} s), the table of `python -m cosim compare`:\n")
    w("```\n" + metrics_block(demo_rows) + "\n```\n")
    w(f"![demo comparison]({COMPARE_FIGURE})\n")

    w("## 7. The published gains from the paper's initial angle\n")
    w("| gains | theta2(0) [rad] | " + " | ".join(LABELS.values()) + " |")
    w("|---|---|" + "---|" * len(LABELS))
    for preset in GAIN_SETS:
        for angle in POINT_ANGLES:
            cells = []
            for c in LABELS:
                r = point_row(points[preset], c, angle)
                cells.append(f"diverged at {_g(r['diverged_at'])} s" if r["diverged_at"]
                             is not None else ("stabilised" if r["stabilized"]
                                               else "not stabilised"))
            w(f"| {GAIN_SETS[preset]} | {angle:g} | " + " | ".join(cells) + " |")
    w("")

    w("## 8. How this report was made\n")
    w(f"`python -m cosim report --basin {config.basin_points} --mc-samples {config.mc_samples} "
      f"--mc-bounds {','.join(f'{e:g}' for e in config.mc_bounds)} --seed {config.seed} "
      f"--t-end {config.t_end:g}`; {total_runs} runs in {wall:.0f} s of sweeps.\n")
    w("| sweep | runs | file |")
    w("|---|---|---|")
    for name, s in summaries.items():
        w(f"| {name} | {s.total} | `{SWEEP_FOLDER}/{Path(s.path).name}` |")
    w("")
    return "\n".join(out)


def _write_text(path: Path, text: str) -> None:
    with atomic_open(path, encoding="utf-8") as f:
        f.write(text)


def build_report(config: ReportConfig, out_dir: Path, fmu: Path, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False,
                 progress: bool = True) -> Path:
    """Run the report's sweeps and write ``out_dir/report.md`` with its figures.

    Parameters
    ----------
    config : ReportConfig
    out_dir : Path
        Folder of the report; the sweeps go to ``out_dir/sweeps``.
    fmu : Path
        The plant FMU.
    workers, scheduler
        As for :func:`cosim.sweep.open_executor`.
    resume : bool
        Keep the finished runs of sweep files of the same specification.
    progress : bool
        Progress bars on stderr.

    Returns
    -------
    Path
        The report.

    Raises
    ------
    SweepSpecError
        On an invalid configuration or a sweep file that cannot be resumed.
    SweepError
        If runs failed.
    """
    import pandas as pd

    from cosim.results import check_writable
    from cosim.runner import simulate

    from ..compare import plot as plot_compare

    out_dir = Path(out_dir)
    sweep_dir = out_dir / SWEEP_FOLDER
    report = check_writable(out_dir / REPORT_NAME)
    check_writable(sweep_dir / "x.csv")
    specs = check_config(config)
    summaries = {}
    with open_executor(workers, scheduler) as executor:
        for name, spec in specs.items():
            summary = run_sweep(spec, sweep_dir / f"{name}.csv", fmu, executor, resume=resume,
                                overwrite=not resume, progress=progress, label=name)
            if summary.failed:
                index, message = summary.failed[0]
                raise SweepError(f"{len(summary.failed)} runs of sweep {name} failed (first: "
                                 f"run {index}: {message})")
            summaries[name] = summary
    frames = {name: pd.read_csv(s.path) for name, s in summaries.items()}
    points = {p: frames[f"points_{p}"] for p in GAIN_SETS}
    basins = {p: frames[f"basin_{p}"] for p in GAIN_SETS}
    mc = {p: frames[f"mc_{p}"] for p in GAIN_SETS}

    # The demo comparison's time series (Fig. 3 panels and d_hat), run directly.
    demo = make_scenario("demo", t_end=config.t_end)
    runs = {v: simulate(replace(demo, controller=v), "fmu", fmu) for v in Variant}
    estimate = estimate_quality(replace(demo, controller=Variant.SMC_ANN),
                                runs[Variant.SMC_ANN].frame)
    plot_compare(runs, demo, out_dir / COMPARE_FIGURE)
    plot_basins(basins, config, out_dir / BASIN_FIGURE)
    plot_mc({p: mc_success(f) for p, f in mc.items()}, config, out_dir / MC_FIGURE)
    text = render(config, points, basins, mc, eigenvalue_table(config), errata_numbers(),
                  estimate, summaries)
    _write_text(report, text)
    return report

