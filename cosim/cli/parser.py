"""The command line's parser: ``python -m cosim {run,system,compare,sweep,report,animate,identify} ...``.

:func:`build_parser` is the one definition of every flag; the documentation's
CLI reference is generated from it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from furuta_model import paper, parameter_names

from controllers import gain_names
from controllers.swingup import CATCH_NAMES
from cosim.config import PRESETS
from cosim.distribution import DISTRIBUTION, version
from cosim.plant import BACKENDS, DEFAULT_PLANT, INTERFACES
from cosim.registry import BUILTINS, SMC_NAMES
from cosim.system import COUPLINGS
from cosim.variables import initial_state_units

from .arguments import (
    HELP,
    controller_list,
    controller_param,
    count,
    float_list,
    from_spec,
    name_list,
    nonnegative,
    plant_assignment,
    positive_count,
    starts,
)

_CONTROLLER_FORMS = f"{', '.join(BUILTINS)}, PATH.py:ClassName or package.module:ClassName"
_FMU_HELP = (
    f"plant FMU (default: the native edition {DEFAULT_PLANT.as_posix()}, in a clone's "
    f"build/, else the one the package carries)"
)


class UsageError(ValueError):
    """Bad command-line input."""


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2, and no abbreviated flags.

    (``--controller`` would otherwise be taken for ``--controllers`` or
    ``--controller-param`` where it does not exist.)
    """

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


# -- flags ------------------------------------------------------------------------

#: The scenario settings that ``run`` and ``compare`` take as flags (their dest names).
SCENARIO_FLAGS = (
    "controller",
    *initial_state_units(),
    "theta1_ref",
    "param_error",
    *gain_names(),
    "t_end",
    "step",
    "encoder_counts",
    "noise_std",
    "rate_filter",
    "noise_seed",
)


def _add_controller_param_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--controller-param",
        type=controller_param,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a parameter of the controller (repeatable); "
        "'--controller-param help' lists them with the values this command "
        "line gives them, their defaults and units",
    )


#: The preset of ``run`` and ``compare`` when none is given.  Their ``--preset``
#: defaults to None, so that ``run --system`` can tell that it was given.
DEFAULT_PRESET = "demo"


def _add_scenario_flags(p: argparse.ArgumentParser, with_controller: bool) -> None:
    p.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default=None,
        help=f"base scenario (default: {DEFAULT_PRESET}); explicit flags override it",
    )
    if with_controller:
        p.add_argument(
            "--controller",
            default=None,
            metavar="NAME",
            help=f"controller: {_CONTROLLER_FORMS} (default: smc-ann)",
        )
    _add_controller_param_flag(p)
    for name, unit in {**initial_state_units(), "theta1_ref": "rad"}.items():
        p.add_argument(f"--{name.replace('_', '-')}", type=float, metavar="X", help=f"[{unit}]")
    p.add_argument(
        "--param-error",
        type=float,
        metavar="E",
        help=f"relative error of the controller's m2 l1 l2 I1 I2 (paper: {paper.MODEL_ERROR:g})",
    )
    for name in gain_names():
        p.add_argument(
            f"--{name.replace('_', '-')}", type=float, metavar="X", help="gain of the SMC variants"
        )
    p.add_argument("--t-end", type=float, metavar="S", help="final time [s]")
    p.add_argument(
        "--step",
        type=float,
        metavar="H",
        help=f"communication step = controller period [s] (default {paper.STEP:g})",
    )
    p.add_argument(
        "--plant",
        type=plant_assignment,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help=f"plant parameter ({', '.join(parameter_names())})",
    )
    p.add_argument(
        "--plant-file",
        type=Path,
        default=None,
        metavar="FIT.json",
        help="plant parameters from a fit of 'identify' (--plant overrides them)",
    )
    _add_sensor_flags(p)
    p.add_argument("--fmu", type=Path, default=None, help=_FMU_HELP)
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="fmu",
        help="fmu: the FMU through fmpy; python: the same slave in-process",
    )


def _add_sensor_flags(p: argparse.ArgumentParser) -> None:
    """The sensor of cosim.sensor: what the controller sees (the CSV logs the true state)."""
    p.add_argument(
        "--encoder-counts",
        type=positive_count,
        default=None,
        metavar="N",
        help="encoder counts per revolution quantising theta1 and theta2 as the "
        "controller sees them (default: exact angles)",
    )
    p.add_argument(
        "--noise-std",
        type=nonnegative("rad"),
        default=None,
        metavar="SIGMA",
        help="standard deviation of the angle noise [rad] (default 0)",
    )
    p.add_argument(
        "--rate-filter",
        type=nonnegative("s"),
        default=None,
        metavar="TAU",
        help="time constant of the rates' filtered difference [s] (default 0: "
        "the raw difference); any sensor flag makes the rates estimated",
    )
    p.add_argument(
        "--noise-seed",
        type=count,
        default=None,
        metavar="S",
        help="seed of the angle noise (default 0)",
    )


def _add_cluster_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers",
        type=count,
        default=None,
        metavar="N",
        help="LocalCluster workers, one process each (default: the core count; "
        "0: run in this process without Dask)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="use the existing Dask cluster at ADDRESS (tcp://host:port) instead",
    )
    p.add_argument("--fmu", type=Path, default=None, help=_FMU_HELP)
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def _add_run_parser(sub) -> None:
    run = sub.add_parser("run", help="one closed-loop run to CSV")
    _add_scenario_flags(run, with_controller=True)
    run.add_argument(
        "--catch",
        choices=CATCH_NAMES,
        default=None,
        help="with --controller swingup (or --preset swingup): the balancing "
        "controller it hands over to (default lqr)",
    )
    run.add_argument(
        "--system",
        type=Path,
        default=None,
        metavar="SSP",
        help="the same as 'system SSP' (an alias: with --coupling and --out "
        "only, no scenario flag)",
    )
    run.add_argument(
        "--coupling",
        choices=COUPLINGS,
        default="gauss-seidel",
        help="with --system: as 'system --coupling'",
    )
    run.add_argument(
        "--out", type=Path, default=None, help="CSV path (default results/<controller>.csv)"
    )
    run.add_argument(
        "--interface",
        choices=INTERFACES,
        default="co-simulation",
        help="model-exchange: integrate the plant's Model Exchange interface "
        "in the master with CVode (torque held over each step); needs an "
        "FMU that has one (build/fmi3/ or build/native/)",
    )
    run.add_argument(
        "--rtol",
        type=float,
        default=None,
        metavar="R",
        help="with --interface model-exchange: CVode's relative tolerance (default 1e-10)",
    )


def _add_system_parser(sub) -> None:
    p = sub.add_parser(
        "system",
        help="one run of an SSP system of FMUs (plant + controller "
        "FMU) to CSV; its scenario comes from the file",
    )
    p.add_argument("ssp", type=Path, metavar="SSP", help="the system file (.ssp)")
    p.add_argument(
        "--coupling",
        choices=COUPLINGS,
        default="gauss-seidel",
        help="exchange order (default gauss-seidel; jacobi reproduces libcosim)",
    )
    p.add_argument(
        "--out", type=Path, default=None, help="CSV path (default results/<SSP file stem>.csv)"
    )


def _add_compare_parser(sub) -> None:
    cmp_ = sub.add_parser(
        "compare",
        help="controllers on one scenario (default the three SMC variants): CSVs, plot, metrics",
    )
    _add_scenario_flags(cmp_, with_controller=False)
    cmp_.add_argument(
        "--controllers",
        type=controller_list,
        default=SMC_NAMES,
        metavar="LIST",
        help=f"comma-separated controllers ({_CONTROLLER_FORMS}; default: {','.join(SMC_NAMES)})",
    )
    cmp_.add_argument(
        "--out-dir",
        type=Path,
        default=Path("results"),
        help="folder of the CSVs and compare.png (default results)",
    )
    cmp_.add_argument(
        "--no-figure",
        action="store_true",
        help="write the CSVs and the table only, not compare.png (the figure "
        "needs the studies extra; the rest needs only the core)",
    )


def _add_sweep_parser(sub, flags: bool = True) -> None:
    p = sub.add_parser("sweep", help="many runs on Dask: grid and Monte Carlo, one CSV row each")
    if not flags:
        return
    from cosim.studies.sweep import DEFAULT_ERROR_BOUND, parse_controllers

    # parsed with the controllers known (an axis may name a controller's parameter)
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=START:STOP:COUNT|NAME=v1,v2,...",
        help="a sweep axis (repeatable; the runs are the Cartesian product): a run "
        "setting with underscores (theta2_0, lambda_u, ...), plant.NAME, "
        "model_error.NAME, param_error_max with --monte-carlo, or a "
        "parameter of the controllers",
    )
    p.add_argument(
        "--controllers",
        type=from_spec(parse_controllers),
        default=None,
        metavar="LIST",
        help=f"comma-separated controllers ({_CONTROLLER_FORMS}; default: the three SMC variants)",
    )
    _add_controller_param_flag(p)
    p.add_argument(
        "--preset", choices=sorted(PRESETS), default="demo", help="base scenario (default: demo)"
    )
    p.add_argument(
        "--monte-carlo",
        type=count,
        default=0,
        metavar="N",
        help="Monte Carlo samples per grid point (default 0: none)",
    )
    p.add_argument(
        "--param-error-max",
        type=float,
        default=None,
        metavar="E",
        help="Monte Carlo bound: each of m2 l1 l2 I1 I2 of the controller's model "
        f"gets an error uniform in [-E, E] (default {DEFAULT_ERROR_BOUND:g})",
    )
    p.add_argument(
        "--seed",
        type=count,
        default=0,
        metavar="S",
        help="seed of the Monte Carlo draws (default 0)",
    )
    p.add_argument("--t-end", type=float, default=None, metavar="S", help="final time [s]")
    p.add_argument(
        "--plant-file",
        type=Path,
        default=None,
        metavar="FIT.json",
        help="plant parameters of every run from a fit of 'identify' (a grid "
        "axis plant.NAME sweeps one of them instead)",
    )
    _add_cluster_flags(p)
    p.add_argument(
        "--out",
        type=Path,
        default=Path("results") / "sweep.csv",
        help="output CSV (default results/sweep.csv)",
    )
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--resume", action="store_true", help="keep the runs already in --out, run the others"
    )
    mode.add_argument("--overwrite", action="store_true", help="replace an existing --out")


def _add_report_parser(sub, flags: bool = True) -> None:
    p = sub.add_parser("report", help="run the sweeps of the reproduction report and write it")
    if not flags:
        return
    from cosim.studies.report import ReportConfig

    d = ReportConfig()
    p.add_argument(
        "--out-dir",
        type=Path,
        default=Path("results"),
        help="folder of report.md, its figures and sweeps/ (default results)",
    )
    p.add_argument(
        "--basin",
        type=count,
        default=d.basin_points,
        metavar="N",
        help=f"points per axis of the basin maps (default {d.basin_points})",
    )
    p.add_argument(
        "--mc-samples",
        type=count,
        default=d.mc_samples,
        metavar="N",
        help=f"Monte Carlo samples per error bound (default {d.mc_samples})",
    )
    p.add_argument(
        "--mc-bounds",
        type=float_list,
        default=d.mc_bounds,
        metavar="E1,E2,...",
        help=f"Monte Carlo error bounds (default {','.join(f'{e:g}' for e in d.mc_bounds)})",
    )
    p.add_argument(
        "--seed",
        type=count,
        default=d.seed,
        metavar="S",
        help=f"seed of the Monte Carlo draws (default {d.seed})",
    )
    p.add_argument(
        "--t-end",
        type=float,
        default=d.t_end,
        metavar="S",
        help=f"final time of every run [s] (default {d.t_end:g})",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the finished runs of sweep files of the same specification",
    )
    _add_cluster_flags(p)


def _add_animate_parser(sub) -> None:
    p = sub.add_parser("animate", help="logged runs as a 3D animation side by side (GIF/MP4)")
    p.add_argument("runs", type=Path, nargs="+", metavar="RUN.csv", help="run CSVs")
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="FILE",
        help="FILE.gif, or FILE.mp4 where ffmpeg is installed",
    )
    p.add_argument(
        "--label",
        action="append",
        default=None,
        metavar="TEXT",
        help="panel title, once per CSV in order (default: the CSV's "
        "controller column, else its file name stem)",
    )
    p.add_argument("--fps", type=int, default=25, help="frames per second (default 25)")
    p.add_argument(
        "--speed",
        type=float,
        default=1.0,
        metavar="X",
        help="simulated seconds per second of animation (default 1: real time)",
    )
    p.add_argument(
        "--size", default=None, metavar="WxH", help="image size [px] (default 300 x 320 per run)"
    )
    p.add_argument(
        "--plant",
        type=plant_assignment,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="plant parameter; l1 and l2 set the drawn lengths (default the paper's)",
    )


def _add_identify_parser(sub, flags: bool = True) -> None:
    p = sub.add_parser(
        "identify",
        help="fit the plant's parameters to a recording of a rig: FIT.json, a figure, a summary",
    )
    if not flags:
        return
    from cosim.identification.recording import signal_assignment as _signal_assignment

    p.add_argument(
        "--data",
        type=Path,
        required=True,
        metavar="REC.csv",
        help="recording: time, theta1, theta2 [, tau] (tau 0 where absent)",
    )
    p.add_argument(
        "--fit",
        type=name_list,
        default=None,
        metavar="NAME,NAME,...",
        help="parameters to estimate (default l1,l2,I1,I2,c1,c2,fc1,fc2)",
    )
    p.add_argument(
        "--fix",
        type=plant_assignment,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a fixed parameter value (repeatable; the others not fitted keep their defaults)",
    )
    p.add_argument(
        "--start",
        type=plant_assignment,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="starting value of a fitted parameter (repeatable)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("results") / "FIT.json",
        metavar="FIT.json",
        help="the fit (default results/FIT.json)",
    )
    p.add_argument(
        "--figure",
        type=Path,
        default=None,
        metavar="PNG",
        help="measured against fitted angles (default: --out with .png)",
    )
    p.add_argument(
        "--fmu",
        type=Path,
        default=None,
        help="plant FMU (default: the native edition, build/native/)",
    )
    p.add_argument(
        "--column",
        type=_signal_assignment("column"),
        action="append",
        default=[],
        metavar="SIGNAL=NAME",
        help="the CSV's column of a signal (repeatable)",
    )
    p.add_argument(
        "--sign",
        type=_signal_assignment("sign"),
        action="append",
        default=[],
        metavar="SIGNAL=+1|-1",
        help="sign of a signal (model = sign (csv + offset))",
    )
    p.add_argument(
        "--offset",
        type=_signal_assignment("offset"),
        action="append",
        default=[],
        metavar="SIGNAL=VALUE",
        help="offset added to a signal's CSV values",
    )
    p.add_argument(
        "--arm-sign",
        choices=("both", "+1", "-1"),
        default="both",
        help="the recording's theta1 is the model's (+1) or reversed (-1); "
        "both: fit each and keep the better (default)",
    )
    p.add_argument(
        "--horizons",
        type=float_list,
        default=None,
        metavar="F1,F2,...,1",
        help="growing horizons, fractions of the recording (default 0.1,0.3,1)",
    )
    p.add_argument(
        "--starts",
        type=starts,
        default=1,
        metavar="N",
        help="starting points per arm sign (default 1: the start values only)",
    )
    p.add_argument(
        "--seed",
        type=count,
        default=0,
        metavar="S",
        help="seed of the multi-start draws (default 0)",
    )
    p.add_argument(
        "--workers",
        type=starts,
        default=None,
        metavar="N",
        help="processes for the fits, one per arm sign and start (default: one "
        "per core; 1: in this process); the result does not depend on it",
    )


def build_parser(command: str | None = None, description: str = "") -> argparse.ArgumentParser:
    """The parser of every subcommand; with ``command``, ``sweep``, ``report`` and
    ``identify`` get their flags only if they are that command.

    Their flags need their modules (numpy, the sweep planner), which ``run``
    must not pay for at start-up; ``--help`` still lists them.
    """
    parser = _Parser(prog="python -m cosim", description=description)
    parser.add_argument("--version", action="version", version=f"{DISTRIBUTION} {version()}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, required=True)
    _add_run_parser(sub)
    _add_system_parser(sub)
    _add_compare_parser(sub)
    _add_sweep_parser(sub, flags=command in (None, "sweep"))
    _add_report_parser(sub, flags=command in (None, "report"))
    _add_animate_parser(sub)
    _add_identify_parser(sub, flags=command in (None, "identify"))
    return parser


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The subcommands of ``parser`` (:func:`build_parser`), by name, in their order."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


__all__ = ["HELP", "SCENARIO_FLAGS", "UsageError", "build_parser", "plant_assignment"]
