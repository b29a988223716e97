"""``python -m cosim compare``: the paper's comparison (Fig. 3) on one scenario.

Runs smc-sgn, smc-sat and smc-ann (or the controllers given, e.g. with
``lqr`` as a fourth curve) on the same scenario, writes one CSV each
(``<controller>.csv``, a plug-in's named after its class) and ``compare.png``
with the panels of Fig. 3:

(a) theta1(t), (b) theta2(t), (c) phase portrait theta2-omega2 of SMC
(smc-sat), (d) the same for SMC+ANN, (e) tau(t), (f) d_hat against the actual
disturbance d of the sliding variable (see
:meth:`controllers.SlidingModeController.actual_disturbance`: the rate of s
that the true plant gives minus what the controller's model predicts).  With
other controllers, (c) and (d) show the first two controllers' phase
portraits and (f) is drawn when smc-ann is among them.

:func:`compare` returns the runs, their metrics (:mod:`cosim.studies.metrics`)
and the files written; the CLI prints the table (:func:`format_table`).  A
diverged variant is kept up to its divergence and marked in the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers import LQR, Variant
from cosim import registry
from cosim.api import simulate
from cosim.config import Scenario, ScenarioError, with_controller
from cosim.results import check_writable, save_figure, write_csv
from cosim.variables import PLANT_OUTPUTS, TORQUE

from .metrics import compute_metrics

PLOT_NAME = "compare.png"


def actual_disturbance(scenario: Scenario, frame) -> np.ndarray:
    """The disturbance d of s at each logged row [rad/s] (NaN where no torque)."""
    controller = registry.build_controller(scenario)
    values = frame[[*PLANT_OUTPUTS, TORQUE]].to_numpy()
    out = np.full(len(values), np.nan)
    for i, (*x, tau) in enumerate(values):
        if math.isfinite(tau):
            out[i] = controller.actual_disturbance(x, tau, scenario.plant)
    return out


def format_table(metrics: dict) -> str:
    """The metrics table as aligned text, one line per variant.

    The columns are the metrics of :mod:`cosim.studies.metrics`, each named by
    its angle (th1: the base theta1, th2: the pendulum theta2).
    """
    header = (
        f"{'controller':<10} {'diverged at [s]':>15} {'settling th1 [s]':>16} "
        f"{'settling th2 [s]':>16} "
        f"{'IAE th1 [rad s]':>15} {'IAE th2 [rad s]':>15} {'int tau^2 [N2m2s]':>17} "
        f"{'TV tau [N m]':>12} {'final |th1| [rad]':>17}"
    )
    lines = [header, "-" * len(header)]

    def num(v, fmt):
        width = int(fmt.split(".")[0])
        return "-".rjust(width) if v is None else format(v, fmt)

    for name, m in metrics.items():
        lines.append(
            f"{name:<10} {num(m['diverged_at'], '15.3f')} {num(m['settling_theta1'], '16.3f')} "
            f"{num(m['settling_theta2'], '16.3f')} "
            f"{m['iae_theta1']:15.4g} {m['iae_theta2']:15.4g} {m['int_tau2']:17.4g} "
            f"{m['tv_tau']:12.4g} {abs(m['final_theta1'] - m['theta1_ref']):17.4g}"
        )
    return "\n".join(lines)


_COLORS = {
    Variant.SMC_SGN.value: "tab:gray",
    Variant.SMC_SAT.value: "tab:blue",
    Variant.SMC_ANN.value: "tab:red",
    LQR: "tab:green",
}
_OTHER_COLORS = ("tab:purple", "tab:orange", "tab:brown", "tab:olive", "tab:cyan")


def _styles(names) -> dict:
    """Colour and title of each controller: the built-ins' colours, then the others'."""
    out, others = {}, iter(_OTHER_COLORS * len(names))
    for name in names:
        out[name] = (_COLORS.get(name) or next(others), registry.title(name))
    return out


def plot(runs: dict, scenario: Scenario, path: Path) -> None:
    """Write the Fig. 3 panels of the runs ``{controller name: RunResult}`` to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # keyed by name (a Variant member hashes by its enum name, not its value)
    runs = {getattr(k, "value", k): r for k, r in runs.items()}
    fig, ax = plt.subplots(3, 2, figsize=(11, 10), constrained_layout=True)
    styles = _styles(list(runs))
    for variant, result in runs.items():
        color, label = styles[variant]
        f = result.frame
        ax[0, 0].plot(f["time"], f["theta1"], color=color, label=label, lw=1)
        ax[0, 1].plot(f["time"], f["theta2"], color=color, label=label, lw=1)
        ax[2, 0].plot(f["time"], f["tau"], color=color, label=label, lw=0.8)
    portraits = [v for v in ("smc-sat", "smc-ann") if v in runs]
    portraits += [v for v in runs if v not in portraits]
    for panel, variant in zip((ax[1, 0], ax[1, 1]), portraits):
        f = runs[variant].frame
        panel.plot(f["theta2"], f["omega2"], color=styles[variant][0], lw=1)
        panel.plot(f["theta2"].iloc[0], f["omega2"].iloc[0], "ko", ms=4, label="start")
        panel.set(xlabel="theta2 [rad]", ylabel="omega2 [rad/s]")
        panel.legend(loc="best")
    for panel, variant, letter in zip((ax[1, 0], ax[1, 1]), portraits, "cd"):
        panel.set_title(f"({letter}) phase portrait, {styles[variant][1]}")
    if "smc-ann" in runs:
        ann = runs["smc-ann"]
        scen_ann = with_controller(scenario, "smc-ann")
        ax[2, 1].plot(
            ann.frame["time"],
            actual_disturbance(scen_ann, ann.frame),
            color="k",
            lw=1,
            label="actual d",
        )
        ax[2, 1].plot(
            ann.frame["time"],
            ann.frame["d_hat"],
            color="tab:red",
            lw=1,
            ls="--",
            label="d_hat (RBF)",
        )
    ax[0, 0].set(title="(a) base angle", xlabel="t [s]", ylabel="theta1 [rad]")
    ax[0, 1].set(title="(b) pendulum angle", xlabel="t [s]", ylabel="theta2 [rad]")
    ax[2, 0].set(title="(e) control torque", xlabel="t [s]", ylabel="tau [N m]")
    ax[2, 1].set(
        title="(f) disturbance of s and its estimate, SMC+ANN", xlabel="t [s]", ylabel="[rad/s]"
    )
    for a in (ax[0, 0], ax[0, 1], ax[2, 0], ax[2, 1]):
        a.legend(loc="best")
        a.grid(alpha=0.3)
    x0 = scenario.initial_state
    fig.suptitle(
        f"Furuta pendulum, theta2(0) = {x0.theta2:g} rad, lambda_u = "
        f"{scenario.params.lambda_u:g}, model error {scenario.param_error:+.0%}"
    )
    save_figure(fig, path)


def controller_scenarios(scenario: Scenario, controllers, params: dict | None = None) -> dict:
    """``{name: scenario}`` of each controller, each with the parameters it declares.

    Each parameter of ``params`` goes to every controller that has it (for
    the SMC variants: the gains); one that no controller has is refused.

    Raises
    ------
    ScenarioError
        On an unknown controller or parameter, or a refused value.
    """
    params = dict(params or {})
    used, out = set(), {}
    for name in controllers:
        try:
            name = registry.canonical_name(name)
            own = {p.name for p in registry.parameters(name)}
        except registry.ControllerSpecError as exc:
            raise ScenarioError(str(exc)) from None
        mine = {k: v for k, v in params.items() if k in own}
        used.update(mine)
        out[name] = with_controller(scenario, name, mine)
    unused = [k for k in params if k not in used]
    if unused:
        raise ScenarioError(
            f"--controller-param {unused[0]}: no controller of "
            f"{', '.join(map(registry.label, out))} has it"
        )
    if len(out) != len(tuple(controllers)):
        raise ScenarioError("a controller is given twice")
    return out


@dataclass(frozen=True)
class Comparison:
    """What :func:`compare` did: the runs, their metrics and the files, by controller name."""

    runs: dict  #: {name: RunResult}
    metrics: dict  #: {label: metrics of cosim.studies.metrics, diverged_at, theta1_ref}
    labels: dict  #: {name: label} (the CSV's name stem)
    csvs: dict  #: {name: Path}
    plot: Path | None  #: compare.png, None when not drawn (``figure=False``)


def compare(
    scenario: Scenario,
    out_dir: Path,
    backend: str = "fmu",
    fmu: Path | None = None,
    controllers=registry.SMC_NAMES,
    controller_params: dict | None = None,
    figure: bool = True,
) -> Comparison:
    """Run the controllers on ``scenario``; write their CSVs and (``figure``, which needs
    matplotlib: the ``studies`` extra) the plot into ``out_dir``."""
    out_dir = Path(out_dir)
    scenarios = controller_scenarios(scenario, controllers, controller_params)
    labels = {name: registry.label(name) for name in scenarios}
    if len(set(labels.values())) != len(labels):
        raise ScenarioError("two controllers would write the same CSV name")
    paths = {v: check_writable(out_dir / f"{labels[v]}.csv") for v in scenarios}
    figure_path = check_writable(out_dir / PLOT_NAME) if figure else None
    runs, metrics = {}, {}
    for variant, scen in scenarios.items():
        result = simulate(scen, fmu, backend)
        runs[variant] = result
        metrics[labels[variant]] = {
            **compute_metrics(
                result.frame, scenario.theta1_ref, result.diverged, registry.full_circle(variant)
            ),
            "diverged_at": result.diverged_at,
            "theta1_ref": scenario.theta1_ref,
        }
    if figure_path is not None:
        plot(runs, scenario, figure_path)  # first: a failing plot leaves no CSV
    for variant, result in runs.items():
        write_csv(result.frame, paths[variant])
    return Comparison(runs, metrics, labels, paths, figure_path)
