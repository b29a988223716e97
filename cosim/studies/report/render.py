"""The report's Markdown text, from the sweeps' frames and the computed numbers
(the claims table: :mod:`.claims_table`)."""

from __future__ import annotations

from pathlib import Path

from furuta_model import UNCERTAIN_PARAMETERS

from ...plant import DEFAULT_PLANT
from .claims import (
    basin_counts,
    error_sensitivity,
    format_eigenvalues,
    mc_success,
    point_row,
    stability,
)
from .claims_table import claims_table
from .config import (
    BASIN_FIGURE,
    COMPARE_FIGURE,
    DEMO_LAMBDA_U,
    GAIN_SETS,
    LABELS,
    LQR,
    LQR_BASIN_FIGURE,
    MC_FIGURE,
    MODEL_ERROR,
    POINT_ANGLES,
    SWEEP_FOLDER,
    ReportConfig,
)
from .text import fraction, number, seconds


def metrics_block(rows: dict) -> str:
    """The demo comparison's metrics table, as :func:`cosim.studies.compare.format_table`
    prints it."""
    from ..compare import format_table

    metrics = {
        c: {
            **{
                k: rows[c][k]
                for k in (
                    "settling_theta1",
                    "settling_theta2",
                    "iae_theta1",
                    "iae_theta2",
                    "int_tau2",
                    "tv_tau",
                    "final_theta1",
                )
            },
            "diverged_at": rows[c]["diverged_at"],
            "theta1_ref": rows[c]["theta1_ref"],
        }
        for c in LABELS
    }
    return format_table(metrics)


def _summary(
    points: dict, basins: dict, success: dict, eig: list, mc: dict, config: ReportConfig
) -> list[str]:
    """The findings in a few sentences, each number from the sweeps."""
    paper_04 = {c: point_row(points["paper"], c, POINT_ANGLES[1]) for c in LABELS}
    demo = {c: point_row(points["demo"], c, POINT_ANGLES[0]) for c in LABELS}
    ev = {row["preset"]: row["cases"]["true plant without damping"] for row in eig}
    counts = {p: basin_counts(f) for p, f in basins.items()}
    out = []
    diverged = [r["diverged_at"] for r in paper_04.values()]
    if all(t is not None for t in diverged):
        fate = f"every variant diverges by t = {number(max(diverged))} s"
    else:
        fate = "not every variant diverges"
    out.append(
        f"- **Published gains**: the linearised sliding dynamics are "
        f"{format_eigenvalues(ev['paper'])} 1/s ({stability(ev['paper'])}); from the "
        f"paper's theta2(0) = {POINT_ANGLES[1]:g} rad {fate}. Stabilised part of the "
        f"basin grid: "
        + ", ".join(f"{LABELS[c]} {fraction(*counts['paper'][c])}" for c in LABELS)
        + "."
    )
    ann, sat = demo["smc-ann"], demo["smc-sat"]
    ref = ann["theta1_ref"]
    out.append(
        f"- **Demo gains** ({DEMO_LAMBDA_U}): {format_eigenvalues(ev['demo'])} 1/s "
        f"({stability(ev['demo'])}). From {POINT_ANGLES[0]:g} rad SMC+ANN ends with "
        f"|theta1| = {number(abs(ann['final_theta1'] - ref))} rad where SMC (sat) keeps "
        f"{number(abs(sat['final_theta1'] - ref))} rad, with "
        f"{number(ann['int_tau2'] / sat['int_tau2'])} times its integral of tau^2, and "
        f"settling times of theta1 {seconds(ann['settling_theta1'])} against "
        f"{seconds(sat['settling_theta1'])} and of theta2 "
        f"{seconds(ann['settling_theta2'])} against {seconds(sat['settling_theta2'])}."
    )
    nonzero = [e for e in config.mc_bounds if e > 0]
    if nonzero:
        e1 = min(nonzero)
        s_demo = success["demo"]
        gap = max(
            abs(s_demo[("smc-ann", e)][0] - s_demo[("smc-sat", e)][0]) for e in config.mc_bounds
        )
        sens = error_sensitivity(mc["demo"], "smc-ann")
        known = {k: v for k, v in sens.items() if v is not None}
        worst = max(known, key=lambda k: abs(known[k])) if known else None
        line = (
            f"- **Independent model errors** (demo gains, from {config.mc_theta2_0:g} rad): "
            f"at E = {e1:.0%}, the smallest non-zero bound, "
            + ", ".join(f"{LABELS[c]} {fraction(*s_demo[(c, e1)])}" for c in LABELS)
            + f" stabilise; SMC+ANN and SMC (sat) differ by at most {gap} of "
            f"{config.mc_samples} samples at any bound."
        )
        if worst is not None:
            line += (
                f" The error that matters most is that of {worst} (correlation of "
                f"e/E with success {known[worst]:+.2f} for SMC+ANN)."
            )
        out.append(line)
    return out


def _lqr_count(frame) -> tuple[int, int]:
    rows = frame[frame["controller"] == LQR]
    return int(rows["stabilized"].sum()), len(rows)


def _lqr_summary(lqr_basin, basins: dict) -> str:
    """The summary's line on the LQR baseline's basin against the SMC variants'."""
    k, n = _lqr_count(lqr_basin)
    best = max(((basin_counts(f)[c][0], c, p) for p, f in basins.items() for c in LABELS))
    return (
        f"- **LQR baseline** (u = -K x, designed on the same {MODEL_ERROR} model, default "
        f"weights): stabilises {fraction(k, n)} of the basin grid; the largest basin of an "
        f"SMC variant is {LABELS[best[1]]} with the {GAIN_SETS[best[2]]}, "
        f"{fraction(best[0], n)}."
    )


def _lqr_basin_section(lqr_basin, basins: dict) -> list[str]:
    """Section 4's paragraph on the LQR baseline's basin."""
    k, n = _lqr_count(lqr_basin)
    diverged = int(lqr_basin.loc[lqr_basin["controller"] == LQR, "diverged_at"].notna().sum())
    ratios = ", ".join(
        f"{LABELS[c]} {basin_counts(f)[c][0]}"
        for p, f in basins.items()
        for c in LABELS
        if p == "demo"
    )
    return [
        f"The LQR baseline (`--controller lqr`: u = -K (x - x_ref), K from the discrete "
        f"Riccati equation of the zero-order-hold model at 0.01 s, linearised at upright "
        f"from the same {MODEL_ERROR} model, Q = diag(1, 10, 0.1, 0.1), R = 1) on the same grid "
        f"(sweep `basin_lqr`; it does not use the sliding-surface gains, so one map): "
        f"stabilised {fraction(k, n)}, diverged {fraction(diverged, n)}; the SMC variants with "
        f"the demo gains: {ratios} of {n}. The same model, sampling and plant with a "
        f"linear design: where the LQR's basin is larger, the SMC variants' smaller "
        f"basin comes from their sliding surface, not from the plant (the LQR's basin is "
        f"itself only a lower bound on what the plant allows).\n",
        f"![LQR basin]({LQR_BASIN_FIGURE})\n",
    ]


def render(
    config: ReportConfig,
    points: dict,
    basins: dict,
    mc: dict,
    eig: list,
    errata: dict,
    estimate: dict,
    summaries: dict,
    lqr_basin=None,
) -> str:
    """The Markdown text of the report from the sweeps' frames and the computations.

    ``lqr_basin``: the LQR baseline's basin sweep, if run (its lines are added).
    """
    success = {preset: mc_success(frame) for preset, frame in mc.items()}
    demo_rows = {c: point_row(points["demo"], c, POINT_ANGLES[0]) for c in LABELS}
    total_runs = sum(s.total for s in summaries.values())
    wall = sum(s.wall_time for s in summaries.values())
    out = []
    w = out.append
    w("# Reproduction report: Furuta pendulum, SMC and SMC+ANN\n")
    w(
        f"Generated by `python -m cosim report` from {total_runs} closed-loop co-simulations "
        f"through the plant FMU (by default the native FMI 2.0 edition "
        f"`{DEFAULT_PLANT.as_posix()}`; fmpy, 100 Hz), each {config.t_end:g} s "
        f"unless it diverged, plus the computations below; every number here comes from "
        f"them. The runs are in `{SWEEP_FOLDER}/*.csv` (one row per run, "
        f"`python -m cosim sweep` format); section 8 lists the sweeps.\n"
    )

    w("In short:\n")
    summary = _summary(points, basins, success, eig, mc, config)
    if lqr_basin is not None:
        summary.append(_lqr_summary(lqr_basin, basins))
    w("\n".join(summary) + "\n")

    w("## 1. The paper's claims against this project\n")
    w(
        "The paper (Applied Example and the discussion of Fig. 3) compares SMC+ANN with "
        '"the traditional SMC" and does not say whether that one switches with sgn or sat, '
        "so both are compared. *Demo scenario*: theta2(0) = "
        f"{POINT_ANGLES[0]:g} rad, {DEMO_LAMBDA_U}, other gains and the {MODEL_ERROR} "
        "model error as "
        "published (`--preset demo`). *Published gains*: `--preset paper`.\n"
    )
    w("\n".join(claims_table(points, mc, estimate, basins, success, config)) + "\n")

    w("## 2. Errata of the paper and how each was verified\n")
    pe = errata["printed_mass_eigs"]
    w(
        f"1. **Signs of Eq. (11).** The printed mass matrix is negative definite: at "
        f"theta2 = 0 its eigenvalues are {pe[0]:.4g} and {pe[1]:.4g} kg m^2 (computed here from "
        f"the printed entries and the paper's values). With its right-hand side the "
        f"linearisation at theta2 = 0 is an oscillation, +-{errata['printed_rate']:.4g}j 1/s: "
        f"a *hanging* pendulum; the corrected (positive-definite) model has the real pair "
        f"+-{errata['upright_rate']:.4g} 1/s of an inverted one. The paper's own M_s and f_s are "
        f"those of the positive-definite model. Verified by "
        f"`tests/models/test_dynamics.py::test_printed_mass_matrix_is_negative_definite`, "
        "`tests/models/test_dynamics.py::"
        "test_printed_eq11_is_project_model_hanging_and_corrected_is_l1_flipped`, "
        "`tests/models/test_dynamics.py::"
        "test_linearised_printed_eq11_oscillates_while_project_model_is_unstable` "
        f"and the symbolic Lagrangian derivation "
        f"`tests/models/test_dynamics.py::test_accelerations_match_lagrangian`."
    )
    w(
        f"2. **The missing m2 in f_s.** The bracket `2 I1 + 2 l1^2 + ...` adds a length^2 to "
        f"an inertia; it must read `2 I1 + 2 l1^2 m2`: {errata['fs_bracket']:.4g} kg m^2 "
        f"against the printed {errata['fs_bracket_misprint']:.4g} for the paper's values "
        f"({100 * (errata['fs_bracket_misprint'] / errata['fs_bracket'] - 1):+.0f} %). Verified "
        "by `tests/controllers/test_controllers.py::TestClosedForms::"
        "test_ms_fs_equal_mirrored_corrected_closed_forms` "
        f"(the corrected closed forms equal the project's numerical M_s, f_s to 1e-12) and "
        f"`tests/controllers/test_controllers.py::TestClosedForms::test_misprinted_two_l1_squared_does_not_match`."
    )
    w(
        f"3. **Eq. (12)'s inverse.** It prints `u = -M_s [...]`; Eqs. (6) and (8) have "
        f"`-M_s^-1 [...]`. At upright the controller's M_s is {errata['m_s_upright']:.4g} "
        f"rad/(N m s), so the printed law would apply {errata['m_s_upright'] ** 2:.4g} times "
        f"the torque that makes s' = -kappa sat(s/phi). Verified by "
        "`tests/controllers/test_controllers.py::"
        "test_control_law_imposes_sliding_dynamics_on_its_model` "
        f"(with the inverse, s' = -(d_hat + kappa sw(s)) holds to 1e-11 on the model)."
    )
    paper_case = "paper's theta1 direction, no damping"
    ev_paper = eig[0]["cases"][paper_case]
    w(
        f"4. **Direction of theta1.** The closed forms have the coupling `-m2 l1 l2 cos(theta2)`: "
        f"the paper's positive theta1 (and tau) is this project's negative one (mapping "
        f"theta1 -> -theta1, tau -> -tau, or l1 -> -l1). In the paper's direction the "
        f"published gains give the sliding dynamics {format_eigenvalues(ev_paper)} 1/s "
        f"({stability(ev_paper)}, section 3): the published gains cannot work there, they do "
        f"in this project's direction. Verified by "
        "`tests/controllers/test_controllers.py::TestClosedForms::"
        "test_ms_fs_equal_mirrored_corrected_closed_forms`, "
        "`tests/controllers/test_controllers.py::TestClosedForms::"
        "test_unmirrored_closed_forms_do_not_match` "
        "and `tests/models/test_dynamics.py::"
        "test_printed_mass_matrix_is_minus_project_mass_with_l1_flipped`.\n"
    )

    w("## 3. Linearised sliding dynamics at upright\n")
    w(
        "Eigenvalues [1/s] of the closed loop under the equivalent control "
        "u_eq = -(f_s + sdot_r) / M_s (s' = 0) of the plant itself, linearised at x = 0 by "
        "central differences and restricted to the plane s = 0 (computed by "
        "`cosim.studies.report.sliding_eigenvalues`). The paper's direction is the surface with "
        "alpha_a, lambda_a negated.\n"
    )
    cases = list(eig[0]["cases"])
    w("| gains | " + " | ".join(cases) + " |")
    w("|---|" + "---|" * len(cases))
    for row in eig:
        g = row["gains"]
        cells = [f"{format_eigenvalues(ev)} ({stability(ev)})" for ev in row["cases"].values()]
        w(
            f"| {row['preset']}: alpha_a {g.alpha_a:g}, alpha_u {g.alpha_u:g}, lambda_a "
            f"{g.lambda_a:g}, lambda_u {g.lambda_u:g} | " + " | ".join(cells) + " |"
        )
    w("")

    w("## 4. Basins of attraction\n")
    n = config.basin_points
    w(
        f"Runs from theta2(0) in [{config.basin_theta2[0]:g}, {config.basin_theta2[1]:g}] rad x "
        f"omega2(0) in [{config.basin_omega2[0]:g}, {config.basin_omega2[1]:g}] rad/s "
        f"({n} x {n} points, theta1(0) = omega1(0) = 0), {MODEL_ERROR} model error, "
        f"{config.t_end:g} s. "
        f"*Stabilised*: not diverged and |theta2| < 1 deg during the last second.\n"
    )
    w(f"![basins]({BASIN_FIGURE})\n")
    w("| gains | " + " | ".join(LABELS.values()) + " |")
    w("|---|" + "---|" * len(LABELS))
    for preset, frame in basins.items():
        counts = basin_counts(frame)
        w(f"| {GAIN_SETS[preset]} | " + " | ".join(fraction(*counts[c]) for c in LABELS) + " |")
    w("")
    if lqr_basin is not None:
        for line in _lqr_basin_section(lqr_basin, basins):
            w(line)

    w("## 5. Robustness: success rate against the model-error bound\n")
    w(
        f"Monte Carlo from theta2(0) = {config.mc_theta2_0:g} rad: each of m2 l1 l2 I1 I2 of "
        f"the controller's model gets its own relative error, uniform in [-E, E] "
        f"({config.mc_samples} samples per bound, seed {config.seed}; the same draws for every "
        f"controller and both gain sets). Stabilised runs / samples:\n"
    )
    w(f"![monte carlo]({MC_FIGURE})\n")
    header = [f"{LABELS[c]}, {p}" for p in success for c in LABELS]
    w("| E | " + " | ".join(header) + " |")
    w("|---|" + "---|" * len(header))
    for e in config.mc_bounds:
        w(
            f"| {e:.0%} | "
            + " | ".join(fraction(*success[p][(c, e)]) for p in success for c in LABELS)
            + " |"
        )
    w("")
    w(
        "Which errors break it: the correlation of each parameter's normalised error e/E with "
        "success (runs with E > 0 pooled; negative: overestimating that parameter makes "
        "failure more likely; - where success does not vary):\n"
    )
    w("| parameter | " + " | ".join(header) + " |")
    w("|---|" + "---|" * len(header))
    sens = {(p, c): error_sensitivity(mc[p], c) for p in success for c in LABELS}
    for name in UNCERTAIN_PARAMETERS:
        w(
            f"| {name} | "
            + " | ".join(
                "-" if sens[(p, c)][name] is None else f"{sens[(p, c)][name]:+.2f}"
                for p in success
                for c in LABELS
            )
            + " |"
        )
    w("")

    w("## 6. The demo comparison\n")
    w(
        f"`--preset demo` (theta2(0) = {POINT_ANGLES[0]:g} rad, {DEMO_LAMBDA_U}, "
        f"{MODEL_ERROR} model "
        f"error, {config.t_end:g} s), the table of `python -m cosim compare`:\n"
    )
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
                cells.append(
                    f"diverged at {number(r['diverged_at'])} s"
                    if r["diverged_at"] is not None
                    else ("stabilised" if r["stabilized"] else "not stabilised")
                )
            w(f"| {GAIN_SETS[preset]} | {angle:g} | " + " | ".join(cells) + " |")
    w("")

    w("## 8. How this report was made\n")
    w(
        f"`python -m cosim report --basin {config.basin_points} --mc-samples {config.mc_samples} "
        f"--mc-bounds {','.join(f'{e:g}' for e in config.mc_bounds)} --seed {config.seed} "
        f"--t-end {config.t_end:g}`; {total_runs} runs in {wall:.0f} s of sweeps.\n"
    )
    w("| sweep | runs | file |")
    w("|---|---|---|")
    for name, s in summaries.items():
        w(f"| {name} | {s.total} | `{SWEEP_FOLDER}/{Path(s.path).name}` |")
    w("")
    return "\n".join(out)
