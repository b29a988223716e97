"""The report's figures: basin maps and Monte Carlo success rates."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.results import save_figure

from .claims import _rows
from .config import GAIN_SETS, LABELS, LQR, LQR_LABEL, MODEL_ERROR, POINT_ANGLES, ReportConfig

_BASIN_COLORS = ["#d9544d", "#f2c14e", "#3c9a5f"]  # diverged, survived, stabilised


def _save(fig, path: Path) -> None:
    save_figure(fig, path)


def plot_basins(basins: dict, config: ReportConfig, path: Path) -> None:
    """Basin maps: one row per gain set, one column per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    colors = _BASIN_COLORS
    fig, axes = plt.subplots(
        len(basins),
        len(LABELS),
        figsize=(4.2 * len(LABELS), 3.8 * len(basins)),
        constrained_layout=True,
        squeeze=False,
    )
    for r, (preset, frame) in enumerate(basins.items()):
        for c, controller in enumerate(LABELS):
            ax = axes[r, c]
            k, n = _draw_basin(ax, _rows(frame, controller=controller))
            ax.set_title(
                f"{LABELS[controller]}, {GAIN_SETS[preset]}\nstabilised {k}/{n}", fontsize=9
            )
    handles = [
        Patch(color=colors[2], label="stabilised"),
        Patch(color=colors[1], label="not diverged, not stabilised"),
        Patch(color=colors[0], label="diverged"),
        *axes[0, 0].get_legend_handles_labels()[0],
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=5, fontsize=8)
    fig.suptitle(
        f"Basins of attraction over theta2(0) x omega2(0) "
        f"(theta1(0) = omega1(0) = 0, {config.t_end:g} s runs)"
    )
    _save(fig, path)


def _draw_basin(ax, rows) -> tuple[int, int]:
    """One basin map of a controller's rows on ``ax``; (stabilised, points)."""
    from matplotlib.colors import ListedColormap

    grid = rows.pivot(index="omega2_0", columns="theta2_0", values="stabilized")
    diverged = rows.pivot(index="omega2_0", columns="theta2_0", values="diverged_at")
    code = np.where(grid.to_numpy() == 1, 2, np.where(diverged.isna().to_numpy(), 1, 0))
    th, om = grid.columns.to_numpy(), grid.index.to_numpy()
    dth = (th[-1] - th[0]) / (len(th) - 1) / 2
    dom = (om[-1] - om[0]) / (len(om) - 1) / 2
    ax.imshow(
        code,
        origin="lower",
        cmap=ListedColormap(_BASIN_COLORS),
        vmin=0,
        vmax=2,
        aspect="auto",
        extent=(th[0] - dth, th[-1] + dth, om[0] - dom, om[-1] + dom),
        interpolation="nearest",
    )
    ax.plot([POINT_ANGLES[0]], [0.0], "k^", ms=6, label=f"demo start ({POINT_ANGLES[0]:g} rad)")
    ax.plot(
        [POINT_ANGLES[1]],
        [0.0],
        "ks",
        ms=6,
        mfc="none",
        label=f"paper start ({POINT_ANGLES[1]:g} rad)",
    )
    ax.set(xlabel="theta2(0) [rad]", ylabel="omega2(0) [rad/s]")
    return int((code == 2).sum()), code.size


def plot_lqr_basin(frame, config: ReportConfig, path: Path) -> None:
    """The LQR baseline's basin map, on the grid of the SMC variants' maps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    fig, ax = plt.subplots(figsize=(5.2, 4.4), constrained_layout=True)
    k, n = _draw_basin(ax, _rows(frame, controller=LQR))
    ax.set_title(
        f"{LQR_LABEL} (default weights), {MODEL_ERROR} model error\nstabilised {k}/{n}", fontsize=9
    )
    handles = [
        Patch(color=_BASIN_COLORS[2], label="stabilised"),
        Patch(color=_BASIN_COLORS[1], label="not diverged, not stabilised"),
        Patch(color=_BASIN_COLORS[0], label="diverged"),
        *ax.get_legend_handles_labels()[0],
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=8)
    fig.suptitle(f"LQR basin over theta2(0) x omega2(0) ({config.t_end:g} s runs)", fontsize=10)
    _save(fig, path)


def plot_mc(success: dict, config: ReportConfig, path: Path) -> None:
    """Success rate against the Monte Carlo bound E, one panel per gain set."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = {
        "smc-sgn": ("tab:gray", "o"),
        "smc-sat": ("tab:blue", "s"),
        "smc-ann": ("tab:red", "^"),
    }
    fig, axes = plt.subplots(
        1, len(success), figsize=(5.5 * len(success), 4), constrained_layout=True, squeeze=False
    )
    for ax, (preset, table) in zip(axes[0], success.items()):
        for controller in LABELS:
            bounds = [e for (c, e) in table if c == controller]
            rate = [100.0 * table[(controller, e)][0] / table[(controller, e)][1] for e in bounds]
            color, marker = styles[controller]
            ax.plot(
                np.array(bounds) * 100, rate, color=color, marker=marker, label=LABELS[controller]
            )
        ax.set(
            title=f"{GAIN_SETS[preset]}, theta2(0) = {config.mc_theta2_0:g} rad",
            xlabel="bound E of the model errors [%]",
            ylabel="stabilised [%]",
            ylim=(-5, 105),
        )
        ax.grid(alpha=0.3)
        ax.legend(loc="best")
    fig.suptitle(
        f"Monte Carlo: {config.mc_samples} samples per bound, m2 l1 l2 I1 I2 of the "
        f"controller's model each off by U[-E, E] (seed {config.seed})"
    )
    _save(fig, path)
