"""The report's section on a rig: a torque limit, an encoder and friction (sweeps and text).

Three questions beyond the paper, each answered by a sweep of the demo preset
(its gains, theta2(0) of the Monte Carlo runs):

=============  ===================================================================
name           runs
=============  ===================================================================
rig_mc         Monte Carlo (bound 0.15, the paper's error) of SMC (sat) and
               SMC+ANN, on plant.tau_max (inf, 0.3 N.m) x encoder_counts (0,
               2048; rates filtered at 7 ms, the swing-up preset's sensor)
rig_counts     SMC (sgn), SMC (sat), SMC+ANN from the demo's state, encoder counts
               0 (exact), 8192, 2048, 512, rates by the raw difference: the
               quantisation alone
rig_basin      every other point of the basin grid with the swing-up preset's
               Coulomb friction (fc1, fc2), SMC+ANN and LQR; the same points of
               basin_demo and basin_lqr are the friction-free counterpart
=============  ===================================================================

The chattering is the torque's total variation ``tv_tau`` [N.m] (the sweep's
column): the sum of |tau_{k+1} - tau_k| over the run.
"""

from __future__ import annotations

import math

import numpy as np
from furuta_model import paper

from cosim.config import SWINGUP_PRESET

from ..sweep import ERROR_BOUND, GridAxis, SweepSpec
from .config import LABELS, LQR, LQR_LABEL, ReportConfig

#: The rig's settings, read from the swing-up preset (:data:`cosim.config.SWINGUP_PRESET`).
_RIG_PLANT = SWINGUP_PRESET["plant"]
RIG_TAU_MAX, RIG_FC1, RIG_FC2 = _RIG_PLANT.tau_max, _RIG_PLANT.fc1, _RIG_PLANT.fc2
RIG_COUNTS, RIG_RATE_FILTER = SWINGUP_PRESET["encoder_counts"], SWINGUP_PRESET["rate_filter"]
#: Encoder counts of the quantisation sweep (0: exact angles).
COUNT_LEVELS = (0, 8192, 2048, 512)
#: The paper's error as the Monte Carlo bound of rig_mc [1].
RIG_BOUND = paper.MODEL_ERROR
#: A quarter of the report's Monte Carlo samples: four conditions instead of six bounds.
_SAMPLE_SHARE = 4


def rig_sweeps(config: ReportConfig, basin_axes: tuple[GridAxis, GridAxis]) -> dict:
    """The section's sweeps, by name (module docstring); ``basin_axes`` the report's grid."""
    samples = max(1, config.mc_samples // _SAMPLE_SHARE)
    half = tuple(GridAxis(a.name, a.values[::2]) for a in basin_axes)
    return {
        "rig_mc": SweepSpec(
            "demo",
            axes=(
                GridAxis("theta2_0", (config.mc_theta2_0,)),
                GridAxis(ERROR_BOUND, (RIG_BOUND,)),
                GridAxis("plant.tau_max", (math.inf, RIG_TAU_MAX)),
                GridAxis("encoder_counts", (0.0, float(RIG_COUNTS))),
                GridAxis("rate_filter", (RIG_RATE_FILTER,)),
            ),
            controllers=("smc-sat", "smc-ann"),
            monte_carlo=samples,
            seed=config.seed,
            t_end=config.t_end,
        ),
        "rig_counts": SweepSpec(
            "demo",
            axes=(GridAxis("encoder_counts", tuple(float(c) for c in COUNT_LEVELS)),),
            controllers=tuple(LABELS),
            t_end=config.t_end,
        ),
        "rig_basin": SweepSpec(
            "demo",
            axes=(*half, GridAxis("plant.fc1", (RIG_FC1,)), GridAxis("plant.fc2", (RIG_FC2,))),
            controllers=("smc-ann", LQR),
            t_end=config.t_end,
        ),
    }


def _condition(tau_max: float, counts: float) -> str:
    limit = "no torque limit" if math.isinf(tau_max) else f"tau_max = {tau_max:g} N.m"
    sensor = "exact angles" if counts == 0 else f"{counts:.0f} counts"
    return f"{limit}, {sensor}"


def _median(values) -> str:
    values = np.asarray(values, dtype=float)
    return "-" if len(values) == 0 else f"{np.median(values):.4g}"


def _mc_lines(frame) -> list[str]:
    lines = [
        "| condition | controller | stabilised | median iae_theta2 [rad.s] | median tv_tau [N.m] |",
        "|---|---|---|---|---|",
    ]
    for tau_max in sorted(frame["plant.tau_max"].unique(), reverse=True):
        for counts in sorted(frame["encoder_counts"].unique()):
            rows = frame[(frame["plant.tau_max"] == tau_max) & (frame["encoder_counts"] == counts)]
            both = rows.groupby("sample")["stabilized"].transform("min") == 1
            for c in ("smc-sat", "smc-ann"):
                mine = rows[rows["controller"] == c]
                ok = int(mine["stabilized"].sum())
                common = mine[both[mine.index]]
                lines.append(
                    f"| {_condition(tau_max, counts)} | {LABELS[c]} | {ok}/{len(mine)} "
                    f"| {_median(common['iae_theta2'])} | "
                    f"{_median(common['tv_tau'])} |"
                )
    return lines


def _mc_answer(frame) -> str:
    """Stabilised runs, SMC+ANN against SMC (sat), in each condition."""
    parts = []
    for tau_max in sorted(frame["plant.tau_max"].unique(), reverse=True):
        for counts in sorted(frame["encoder_counts"].unique()):
            rows = frame[(frame["plant.tau_max"] == tau_max) & (frame["encoder_counts"] == counts)]
            ann = int(rows.loc[rows["controller"] == "smc-ann", "stabilized"].sum())
            sat = int(rows.loc[rows["controller"] == "smc-sat", "stabilized"].sum())
            parts.append(f"{_condition(tau_max, counts)}: {ann} against {sat}")
    return "Stabilised, SMC+ANN against SMC (sat): " + "; ".join(parts) + "."


def _counts_answer(frame) -> str:
    """SMC (sgn)'s tv_tau at each count level over its value with exact angles."""
    sgn = frame[frame["controller"] == "smc-sgn"].set_index("encoder_counts")["tv_tau"]
    exact = float(sgn.loc[0])
    ratios = ", ".join(f"{c} counts {float(sgn.loc[c]) / exact:.3g}" for c in COUNT_LEVELS[1:])
    return f"SMC (sgn)'s tv_tau over its value with exact angles: {ratios}."


def _counts_lines(frame) -> list[str]:
    lines = [
        "| encoder counts | " + " | ".join(f"{LABELS[c]} tv_tau [N.m]" for c in LABELS) + " |",
        "|---" * (len(LABELS) + 1) + "|",
    ]
    for counts in COUNT_LEVELS:
        rows = frame[frame["encoder_counts"] == counts]
        cells = []
        for c in LABELS:
            row = rows[rows["controller"] == c].iloc[0]
            cells.append(
                f"{row['tv_tau']:.4g}" + ("" if row["stabilized"] else " (not stabilised)")
            )
        lines.append(f"| {'exact' if counts == 0 else counts} | " + " | ".join(cells) + " |")
    return lines


def _on_points(frame, axes):
    """The rows of ``frame`` at the grid points of ``axes`` (the same doubles: a CSV
    written with repr reads back exactly)."""
    keep = frame["theta2_0"].isin(axes[0].values) & frame["omega2_0"].isin(axes[1].values)
    return frame[keep]


def _basin_lines(rig_basin, basin_demo, basin_lqr, half_axes) -> list[str]:
    lines = ["| controller | without friction | with fc1, fc2 |", "|---|---|---|"]
    for c, label, free in (("smc-ann", LABELS["smc-ann"], basin_demo), (LQR, LQR_LABEL, basin_lqr)):
        before = _on_points(free[free["controller"] == c], half_axes)
        after = rig_basin[rig_basin["controller"] == c]
        lines.append(
            f"| {label} | {int(before['stabilized'].sum())}/{len(before)} | "
            f"{int(after['stabilized'].sum())}/{len(after)} |"
        )
    return lines


def rig_section(number: int, config: ReportConfig, frames: dict, basin_axes) -> str:
    """The section's Markdown, numbered ``number``, from the sweeps' ``frames`` by name."""
    half = tuple(GridAxis(a.name, a.values[::2]) for a in basin_axes)
    samples = max(1, config.mc_samples // _SAMPLE_SHARE)
    out = [
        f"## {number}. A rig: torque limit, encoder and friction\n",
        f"The demo gains on a plant with the swing-up preset's limits (`python -m cosim "
        f"run --preset swingup`): tau_max = {RIG_TAU_MAX:g} N.m, {RIG_COUNTS}-count "
        f"encoders with rates filtered at {RIG_RATE_FILTER * 1000:g} ms, Coulomb friction "
        f"fc1 = {RIG_FC1:g} N.m, fc2 = {RIG_FC2:g} N.m; {config.t_end:g} s runs.\n",
        f"**Does SMC+ANN's advantage over SMC (sat) survive a torque limit and a "
        f"{RIG_COUNTS}-count encoder?** Monte Carlo, {samples} draws per condition "
        f"(bound {RIG_BOUND:g}, seed {config.seed}), theta2(0) = {config.mc_theta2_0:g} "
        f"rad; the medians are over the draws both controllers stabilise "
        f"(`sweeps/rig_mc.csv`):\n",
        *_mc_lines(frames["rig_mc"]),
        "",
        _mc_answer(frames["rig_mc"]) + "\n",
        "**Does the chattering of SMC (sgn) grow with quantisation?** The torque's total "
        "variation from the demo state, rates by the raw difference of the counted angles "
        "(`sweeps/rig_counts.csv`):\n",
        *_counts_lines(frames["rig_counts"]),
        "",
        _counts_answer(frames["rig_counts"]) + "\n",
        f"**How do the basins of SMC+ANN and LQR compare with friction on?** Stabilised "
        f"points of the {len(half[0].values)} x {len(half[1].values)} grid (every other "
        f"point of section 4's; `sweeps/rig_basin.csv`, and the same points of "
        f"`sweeps/basin_demo.csv`, `sweeps/basin_lqr.csv`):\n",
        *_basin_lines(frames["rig_basin"], frames["basin_demo"], frames["basin_lqr"], half),
        "",
    ]
    return "\n".join(out) + "\n"
