"""The parsers of the study subcommands ``sweep``, ``report`` and ``identify``.

Their flags need their modules (numpy, the sweep planner, the report's
configuration), imported inside each function, so that ``run`` does not pay for
them at start-up: :func:`cosim.cli.parser.build_parser` adds the flags only for
the command being run (and for ``--help``).  May import what
:mod:`cosim.cli.parser` may.
"""

from __future__ import annotations

from pathlib import Path

from cosim.config import PRESETS

from .arguments import count, float_list, from_spec, name_list, plant_assignment, starts
from .flags import CONTROLLER_FORMS, add_cluster_flags, add_controller_param_flag


def add_sweep_parser(sub, flags: bool = True) -> None:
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
        help=f"comma-separated controllers ({CONTROLLER_FORMS}; default: the three SMC variants)",
    )
    add_controller_param_flag(p)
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
    add_cluster_flags(p)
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


def add_report_parser(sub, flags: bool = True) -> None:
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
    add_cluster_flags(p)


def add_identify_parser(sub, flags: bool = True) -> None:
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
