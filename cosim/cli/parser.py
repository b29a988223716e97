"""The command line's parser:
``python -m cosim {run,system,compare,sweep,report,animate,identify} ...``.

:func:`build_parser` is the one definition of every flag; the documentation's
CLI reference is generated from it.  Here: the parsers of ``run``, ``system``,
``compare`` and ``animate``; the flag groups they share with others are in
:mod:`cosim.cli.flags`, the parsers of ``sweep``, ``report`` and ``identify`` in
:mod:`cosim.cli.study_parsers`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from furuta_fmi.variables import CO_SIMULATION

from controllers.swingup import CATCH_NAMES
from cosim.distribution import DISTRIBUTION, version
from cosim.plant import INTERFACES
from cosim.registry import SMC_NAMES
from cosim.system import COUPLINGS

from .arguments import HELP, controller_list, plant_assignment
from .flags import CONTROLLER_FORMS, SCENARIO_FLAGS, add_scenario_flags
from .study_parsers import add_identify_parser, add_report_parser, add_sweep_parser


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


def _add_run_parser(sub) -> None:
    run = sub.add_parser("run", help="one closed-loop run to CSV")
    add_scenario_flags(run, with_controller=True)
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
        default=CO_SIMULATION,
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
    add_scenario_flags(cmp_, with_controller=False)
    cmp_.add_argument(
        "--controllers",
        type=controller_list,
        default=SMC_NAMES,
        metavar="LIST",
        help=f"comma-separated controllers ({CONTROLLER_FORMS}; default: {','.join(SMC_NAMES)})",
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
    add_sweep_parser(sub, flags=command in (None, "sweep"))
    add_report_parser(sub, flags=command in (None, "report"))
    _add_animate_parser(sub)
    add_identify_parser(sub, flags=command in (None, "identify"))
    return parser


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The subcommands of ``parser`` (:func:`build_parser`), by name, in their order."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


__all__ = ["HELP", "SCENARIO_FLAGS", "UsageError", "build_parser", "plant_assignment"]
