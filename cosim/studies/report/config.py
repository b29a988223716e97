"""What the report runs and names: its configuration, file names, gain sets and labels."""

from __future__ import annotations

import math
from dataclasses import dataclass

from furuta_model import paper

from controllers import LQR
from cosim import registry

from ..sweep import SweepSpecError

REPORT_NAME = "report.md"
BASIN_FIGURE = "report_basins.png"
MC_FIGURE = "report_mc.png"
COMPARE_FIGURE = "report_compare.png"
LQR_BASIN_FIGURE = "report_basin_lqr.png"
SWEEP_FOLDER = "sweeps"

#: lambda_u of the published gains and of the demo's, as the report writes them.
PAPER_LAMBDA_U = f"lambda_u = {paper.GAINS['lambda_u']:g}"
DEMO_LAMBDA_U = f"lambda_u = {paper.DEMO_GAINS['lambda_u']:g}"
#: The paper's model error as the report writes it ("+15 %").
MODEL_ERROR = f"{paper.MODEL_ERROR * 100:+.0f} %"
#: The two gain sets of the report: preset name -> label.
GAIN_SETS = {
    "paper": f"published gains ({PAPER_LAMBDA_U})",
    "demo": f"demo gains ({DEMO_LAMBDA_U})",
}
#: The SMC variants in the order of the tables, with their titles (:data:`cosim.registry.BUILTINS`).
LABELS = {name: registry.title(name) for name in registry.SMC_NAMES}
#: The LQR baseline's title (its name is :data:`controllers.LQR`); its basin is run beside
#: the SMC variants'.
LQR_LABEL = registry.title(LQR)
#: Preset of the LQR basin sweep: the LQR does not use the sliding-surface gains, so
#: the two gain sets give it the same runs; it is run once, with the demo preset.
LQR_PRESET = "demo"
#: Initial pendulum angles of the point runs [rad]: the demo's and the paper's (~23 deg).
POINT_ANGLES = (paper.DEMO_INITIAL_STATE.theta2, paper.INITIAL_STATE.theta2)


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
