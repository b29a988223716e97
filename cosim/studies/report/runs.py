"""Running the report's studies: its sweeps, the demo runs, then the figures and the text.

The command runs every sweep it needs (:mod:`cosim.studies.sweep`, through the FMU),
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
basin_lqr     the basin grid with the LQR baseline (``lqr``, default weights)
rig_*         a rig's torque limit, encoder and friction (:mod:`.rig`)
============  ===================================================================

Figures: ``report_basins.png`` (basin maps), ``report_basin_lqr.png`` (the
LQR's map), ``report_mc.png`` (success rate against E), ``report_compare.png``
(the panels of the paper's Fig. 3 for the demo scenario,
:func:`cosim.studies.compare.plot`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from controllers import Variant
from cosim.config import make_scenario
from cosim.results import atomic_open

from ..sweep import (
    ERROR_BOUND,
    GridAxis,
    SweepError,
    SweepSpec,
    open_executor,
    plan_runs,
    run_sweep,
)
from .claims import eigenvalue_table, errata_numbers, estimate_quality, mc_success
from .config import (
    BASIN_FIGURE,
    COMPARE_FIGURE,
    GAIN_SETS,
    LQR,
    LQR_BASIN_FIGURE,
    LQR_PRESET,
    MC_FIGURE,
    POINT_ANGLES,
    REPORT_NAME,
    SWEEP_FOLDER,
    ReportConfig,
)
from .plots import plot_basins, plot_lqr_basin, plot_mc
from .render import render
from .rig import rig_section, rig_sweeps

#: The number of the rig's section, after section 8 (how the report was made).
RIG_SECTION = 9


def basin_grid(config: ReportConfig) -> tuple[GridAxis, GridAxis]:
    """The axes theta2(0) x omega2(0) of the basin maps."""
    n = config.basin_points
    return (
        GridAxis("theta2_0", tuple(np.linspace(*config.basin_theta2, n).tolist())),
        GridAxis("omega2_0", tuple(np.linspace(*config.basin_omega2, n).tolist())),
    )


def report_sweeps(config: ReportConfig) -> dict[str, SweepSpec]:
    """The sweeps of the report, by name (see the module docstring)."""
    basin_axes = basin_grid(config)
    specs = {}
    for preset in GAIN_SETS:
        specs[f"points_{preset}"] = SweepSpec(
            preset, axes=(GridAxis("theta2_0", POINT_ANGLES),), t_end=config.t_end
        )
    for preset in GAIN_SETS:
        specs[f"basin_{preset}"] = SweepSpec(preset, axes=basin_axes, t_end=config.t_end)
    for preset in GAIN_SETS:
        specs[f"mc_{preset}"] = SweepSpec(
            preset,
            axes=(
                GridAxis("theta2_0", (config.mc_theta2_0,)),
                GridAxis(ERROR_BOUND, config.mc_bounds),
            ),
            monte_carlo=config.mc_samples,
            seed=config.seed,
            t_end=config.t_end,
        )
    specs["basin_lqr"] = SweepSpec(
        LQR_PRESET, axes=basin_axes, controllers=(LQR,), t_end=config.t_end
    )
    specs.update(rig_sweeps(config, basin_axes))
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


def _write_text(path: Path, text: str) -> None:
    with atomic_open(path, encoding="utf-8") as f:
        f.write(text)


def build_report(
    config: ReportConfig,
    out_dir: Path,
    fmu: Path,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
) -> Path:
    """Run the report's sweeps and write ``out_dir/report.md`` with its figures.

    Parameters
    ----------
    config : ReportConfig
    out_dir : Path
        Folder of the report; the sweeps go to ``out_dir/sweeps``.
    fmu : Path
        The plant FMU.
    workers, scheduler
        As for :func:`cosim.studies.sweep.open_executor`.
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

    from cosim.api import simulate
    from cosim.config import with_controller
    from cosim.results import check_writable

    from ..compare import plot as plot_compare

    out_dir = Path(out_dir)
    sweep_dir = out_dir / SWEEP_FOLDER
    report = check_writable(out_dir / REPORT_NAME)
    check_writable(sweep_dir / "x.csv")
    specs = check_config(config)
    summaries = {}
    with open_executor(workers, scheduler) as executor:
        for name, spec in specs.items():
            summary = run_sweep(
                spec,
                sweep_dir / f"{name}.csv",
                fmu,
                executor,
                resume=resume,
                overwrite=not resume,
                progress=progress,
                label=name,
            )
            if summary.failed:
                index, message = summary.failed[0]
                raise SweepError(
                    f"{len(summary.failed)} runs of sweep {name} failed (first: "
                    f"run {index}: {message})"
                )
            summaries[name] = summary
    frames = {name: pd.read_csv(s.path) for name, s in summaries.items()}
    points = {p: frames[f"points_{p}"] for p in GAIN_SETS}
    basins = {p: frames[f"basin_{p}"] for p in GAIN_SETS}
    mc = {p: frames[f"mc_{p}"] for p in GAIN_SETS}

    # The demo comparison's time series (Fig. 3 panels and d_hat), run directly.
    demo = make_scenario("demo", t_end=config.t_end)
    runs = {v.value: simulate(with_controller(demo, v.value), fmu) for v in Variant}
    estimate = estimate_quality(
        with_controller(demo, Variant.SMC_ANN.value), runs[Variant.SMC_ANN.value].frame
    )
    plot_compare(runs, demo, out_dir / COMPARE_FIGURE)
    plot_basins(basins, config, out_dir / BASIN_FIGURE)
    plot_lqr_basin(frames["basin_lqr"], config, out_dir / LQR_BASIN_FIGURE)
    plot_mc({p: mc_success(f) for p, f in mc.items()}, config, out_dir / MC_FIGURE)
    text = render(
        config,
        points,
        basins,
        mc,
        eigenvalue_table(config),
        errata_numbers(),
        estimate,
        summaries,
        lqr_basin=frames["basin_lqr"],
    )
    text += "\n" + rig_section(RIG_SECTION, config, frames, basin_grid(config))
    _write_text(report, text)
    return report
