"""The report's table of the paper's claims: each claim, what the sweeps show of it
and a verdict, one Markdown row each.

May import what :mod:`cosim.studies.report.render` may (the sweeps' readings of
:mod:`.claims`, the names of :mod:`.config`, the number formats of :mod:`.text`);
:mod:`.render` places the table in the report.
"""

from __future__ import annotations

import math

from ..metrics import THETA1_BAND, THETA2_BAND
from .claims import (
    basin_counts,
    paired_fraction,
    paired_success,
    point_row,
    sign_test_significant,
)
from .config import LABELS, POINT_ANGLES, ReportConfig
from .text import fraction, lower, number, seconds, verdict

#: The settling bands of :mod:`cosim.studies.metrics`, in degrees.
THETA1_DEG, THETA2_DEG = math.degrees(THETA1_BAND), math.degrees(THETA2_BAND)


def claims_table(
    points: dict, mc: dict, estimate: dict, basins: dict, success: dict, config: ReportConfig
) -> list[str]:
    """The table of the paper's claims against what the runs show, one row each, with a
    verdict (the report's section 1)."""
    demo = {c: point_row(points["demo"], c, POINT_ANGLES[0]) for c in LABELS}
    paper_04 = {c: point_row(points["paper"], c, POINT_ANGLES[1]) for c in LABELS}
    paper_02 = {c: point_row(points["paper"], c, POINT_ANGLES[0]) for c in LABELS}
    sgn, sat, ann = demo["smc-sgn"], demo["smc-sat"], demo["smc-ann"]
    mc_demo = mc["demo"]
    e_max = max(config.mc_bounds)

    def paired(metric, baseline, what=""):
        k, n = paired_fraction(mc_demo, metric, "smc-ann", baseline)
        return (
            f"SMC+ANN has the lower {what or metric} than {LABELS[baseline]} in "
            f"{fraction(k, n)} of the Monte Carlo samples (demo gains, E up to {e_max:.0%}) "
            f"where both stabilise"
        )

    lines = ["| claim of the paper | what the runs show | verdict |", "|---|---|---|"]
    # 1. chattering
    smoothing = (
        f"SMC (sat) alone has less ({number(sat['tv_tau'])} N m): the smoothing comes from "
        f"the boundary layer sat(s/phi), not from the network"
        if sat["tv_tau"] <= ann["tv_tau"]
        else f"SMC+ANN has less than SMC (sat) too ({number(sat['tv_tau'])} N m)"
    )
    lines.append(
        f'| "total elimination of the chattering effect" | total variation of tau, demo '
        f"scenario: SMC (sgn) {number(sgn['tv_tau'])} N m, SMC (sat) {number(sat['tv_tau'])} N m, "
        f"SMC+ANN {number(ann['tv_tau'])} N m. {paired('tv_tau', 'smc-sgn', 'total variation')}. "
        f"{smoothing}. | {verdict(ann['tv_tau'] < sgn['tv_tau'])} against SMC (sgn), "
        f"{verdict(ann['tv_tau'] < sat['tv_tau'])} against SMC (sat) |"
    )
    # 2. control effort
    lines.append(
        f'| "reduction in control effort" | integral of tau^2, demo scenario: SMC (sgn) '
        f"{number(sgn['int_tau2'])}, SMC (sat) {number(sat['int_tau2'])}, "
        f"SMC+ANN {number(ann['int_tau2'])}"
        f" N^2 m^2 s. {paired('int_tau2', 'smc-sat', 'integral of tau^2')}. | "
        f"{verdict(ann['int_tau2'] < sgn['int_tau2'])} against SMC (sgn), "
        f"{verdict(ann['int_tau2'] < sat['int_tau2'])} against SMC (sat) |"
    )

    # 3. settling, of each angle ("\\|": a bar inside a table cell)
    def settling(metric):
        return ", ".join(
            f"{LABELS[c]} {seconds(row[metric])}"
            for c, row in (("smc-sgn", sgn), ("smc-sat", sat), ("smc-ann", ann))
        )

    def settling_verdict(metric):
        return (
            f"{verdict(lower(ann[metric], sgn[metric]))} against SMC (sgn), "
            f"{verdict(lower(ann[metric], sat[metric]))} against SMC (sat)"
        )

    lines.append(
        f'| "better stabilization time" | settling times of the demo scenario: of the '
        f"base, \\|theta1 - theta1_ref\\| < {THETA1_DEG:g} deg for good: "
        f"{settling('settling_theta1')}; of the pendulum, \\|theta2\\| < {THETA2_DEG:g} deg "
        f"for good: {settling('settling_theta2')}. "
        f"{paired('settling_theta1', 'smc-sat', 'settling time of theta1')}; "
        f"{paired('settling_theta2', 'smc-sat', 'settling time of theta2')}. | "
        f"base: {settling_verdict('settling_theta1')}; "
        f"pendulum: {settling_verdict('settling_theta2')} |"
    )
    # 4. oscillation
    ref = ann["theta1_ref"]
    final_error = "final \\|theta1\\|"
    removes = (
        "removes"
        if abs(ann["final_theta1"] - ref) < abs(sat["final_theta1"] - ref)
        else "does not remove"
    )
    lines.append(
        f'| "decrease in oscillations to an equilibrium point" | IAE of theta2, demo '
        f"scenario: SMC (sgn) {number(sgn['iae_theta2'])}, SMC (sat) {number(sat['iae_theta2'])}, "
        f"SMC+ANN {number(ann['iae_theta2'])} rad s; final \\|theta1 - ref\\|: "
        f"{number(abs(sgn['final_theta1'] - ref))}, {number(abs(sat['final_theta1'] - ref))}, "
        f"{number(abs(ann['final_theta1'] - ref))} rad. "
        f"{paired('iae_theta2', 'smc-sat', 'IAE of theta2')}; "
        f"{paired('final_theta1', 'smc-sat', final_error)}. | "
        f"pendulum: {verdict(ann['iae_theta2'] < min(sgn['iae_theta2'], sat['iae_theta2']))};"
        f" base: SMC+ANN "
        f"{removes}"
        f" the steady-state error of SMC (sat) |"
    )
    # 5. error estimate
    lines.append(
        f"| \"the network estimates the system's error, not precisely but enough to "
        f'stabilise" (Fig. 3(f)) | demo SMC+ANN run: RMS of the actual disturbance d of s '
        f"{number(estimate['rms_d'])} rad/s, RMS of d_hat - d {number(estimate['rms_error'])} "
        f"rad/s (ratio {number(estimate['ratio'])}), correlation of d_hat and d "
        f"{number(estimate['corr'], 2)}; the run "
        f"{'stabilises' if ann['stabilized'] else 'does not stabilise'}. | "
        f"{'holds' if ann['stabilized'] and estimate['corr'] > 0 else 'does not hold'}"
        f" with the demo gains |"
    )
    # 6. Fig. 3 with the published numbers
    div = ", ".join(
        f"{LABELS[c]} at {number(paper_04[c]['diverged_at'])} s"
        if paper_04[c]["diverged_at"] is not None
        else f"{LABELS[c]} does not"
        for c in LABELS
    )
    stab02 = ", ".join(
        f"{LABELS[c]} {'stabilises' if paper_02[c]['stabilized'] else 'does not stabilise'}"
        for c in LABELS
    )
    all_div = all(paper_04[c]["diverged_at"] is not None for c in LABELS)
    basin_paper = basin_counts(basins["paper"])
    lines.append(
        f"| Fig. 3: every controller recovers from theta2(0) ~ "
        f"{math.degrees(POINT_ANGLES[1]):.0f} deg with the published gains, SMC+ANN best | "
        f"published gains from {POINT_ANGLES[1]:g} rad: diverged "
        f"{div}. From {POINT_ANGLES[0]:g} rad: {stab02}. Basin with the published gains: "
        + ", ".join(f"{LABELS[c]} {fraction(*basin_paper[c])}" for c in LABELS)
        + f" of the grid. | {'does not hold' if all_div else 'partly holds'}: "
        f"Fig. 3 cannot be reproduced with the paper's own numbers |"
    )
    # 7. robustness to the 15 % error
    s_demo = success["demo"]
    only_ann, only_sat = paired_success(mc_demo, "smc-ann", "smc-sat")
    if sign_test_significant(only_ann, only_sat):
        robust = (
            "SMC+ANN more robust than SMC (sat)"
            if only_ann > only_sat
            else "SMC+ANN less robust than SMC (sat)"
        )
    else:
        robust = "no significant difference between SMC+ANN and SMC (sat)"
    lines.append(
        f'| robustness to parameter errors ("15 % error in all parameters") | Monte Carlo '
        f"with independent errors per parameter, demo gains: stabilised at E = "
        f"{e_max:.0%}: "
        + ", ".join(f"{LABELS[c]} {fraction(*s_demo[(c, e_max)])}" for c in LABELS)
        + f". Over all bounds SMC+ANN stabilises {only_ann} samples that SMC (sat) does not, "
        f"and SMC (sat) {only_sat} that SMC+ANN does not (sign test at 2 standard "
        f"deviations). | {robust} |"
    )
    return lines
