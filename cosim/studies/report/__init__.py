"""``python -m cosim report``: the reproduction report, ``results/report.md`` and its figures.

May import the master, ``cosim.studies`` (sweep, compare), controllers, furuta_model, matplotlib.

One module per job, imported one way (each only from those above it):

================  ======================================================================
``config``        what the report runs and names: :class:`ReportConfig`, files, labels
``claims``        numbers that are not simulations (eigenvalues, errata), sweep readings
``plots``         the figures
``claims_table``  the table of the paper's claims against the runs
``render``        the Markdown text
``runs``          :func:`build_report`: runs the sweeps and the demo, writes it all
================  ======================================================================

The public names are re-exported here: ``from cosim.studies.report import build_report``.
"""

from .claims import (
    EIG_ZERO_TOL,
    FD_STEP,
    basin_counts,
    eigenvalue_table,
    errata_numbers,
    error_sensitivity,
    estimate_quality,
    format_eigenvalues,
    mc_success,
    paired_fraction,
    paired_success,
    paper_convention,
    point_row,
    sign_test_significant,
    sliding_eigenvalues,
    stability,
)
from .config import (
    BASIN_FIGURE,
    COMPARE_FIGURE,
    GAIN_SETS,
    LABELS,
    LQR_BASIN_FIGURE,
    MC_FIGURE,
    POINT_ANGLES,
    REPORT_NAME,
    SWEEP_FOLDER,
    ReportConfig,
)
from .plots import plot_basins, plot_lqr_basin, plot_mc
from .render import metrics_block, render
from .runs import build_report, check_config, report_sweeps

__all__ = [
    "BASIN_FIGURE",
    "COMPARE_FIGURE",
    "EIG_ZERO_TOL",
    "FD_STEP",
    "GAIN_SETS",
    "LABELS",
    "LQR_BASIN_FIGURE",
    "MC_FIGURE",
    "POINT_ANGLES",
    "REPORT_NAME",
    "SWEEP_FOLDER",
    "ReportConfig",
    "basin_counts",
    "build_report",
    "check_config",
    "eigenvalue_table",
    "error_sensitivity",
    "errata_numbers",
    "estimate_quality",
    "format_eigenvalues",
    "mc_success",
    "metrics_block",
    "paired_fraction",
    "paired_success",
    "paper_convention",
    "plot_basins",
    "plot_lqr_basin",
    "plot_mc",
    "point_row",
    "render",
    "report_sweeps",
    "sign_test_significant",
    "sliding_eigenvalues",
    "stability",
]
