"""Command line of the master: ``python -m cosim {run,compare} ...``.

Exit status
-----------
0  the run (or every run of ``compare``) finished
1  the FMU or the program failed (message on stderr)
2  usage or invalid input: one line on stderr, nothing written
3  ``run`` only: the closed loop diverged; the CSV up to the divergence row is kept
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from controllers import Variant, gain_names
from furuta_model import parameter_names

from .config import PRESETS, ScenarioError, make_scenario

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_DIVERGED = 0, 1, 2, 3

DEFAULT_FMU = Path("build") / "FurutaPendulum.fmu"


class UsageError(ValueError):
    """Bad command-line input."""


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2."""

    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def _plant_assignment(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    if name not in parameter_names():
        raise argparse.ArgumentTypeError(
            f"unknown plant parameter {name!r}; known: {', '.join(parameter_names())}")
    try:
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name}: {value!r} is not a number") from None


def _add_scenario_flags(p: argparse.ArgumentParser, with_controller: bool) -> None:
    p.add_argument("--preset", choices=sorted(PRESETS), default="demo",
                   help="base scenario (default: demo); explicit flags override it")
    if with_controller:
        p.add_argument("--controller", choices=[v.value for v in Variant], default=None,
                       help="controller variant (default: smc-ann)")
    for name, unit in (("theta1-0", "rad"), ("theta2-0", "rad"), ("omega1-0", "rad/s"),
                       ("omega2-0", "rad/s"), ("theta1-ref", "rad")):
        p.add_argument(f"--{name}", type=float, metavar="X", help=f"[{unit}]")
    p.add_argument("--param-error", type=float, metavar="E",
                   help="relative error of the controller's m2 l1 l2 I1 I2 (paper: 0.15)")
    for name in gain_names():
        p.add_argument(f"--{name.replace('_', '-')}", type=float, metavar="X")
    p.add_argument("--t-end", type=float, metavar="S", help="final time [s]")
    p.add_argument("--step", type=float, metavar="H",
                   help="communication step = controller period [s] (default 0.01)")
    p.add_argument("--plant", type=_plant_assignment, action="append", default=[],
                   metavar="NAME=VALUE", help=f"plant parameter ({', '.join(parameter_names())})")
    p.add_argument("--fmu", type=Path, default=DEFAULT_FMU, help=f"plant FMU (default {DEFAULT_FMU})")
    p.add_argument("--backend", choices=("fmu", "python"), default="fmu",
                   help="fmu: the FMU through fmpy; python: the same slave in-process")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m cosim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, required=True)
    run = sub.add_parser("run", help="one closed-loop run to CSV")
    _add_scenario_flags(run, with_controller=True)
    run.add_argument("--out", type=Path, default=None,
                     help="CSV path (default results/<controller>.csv)")
    cmp_ = sub.add_parser("compare", help="all variants on one scenario: CSVs, plot, metrics")
    _add_scenario_flags(cmp_, with_controller=False)
    cmp_.add_argument("--out-dir", type=Path, default=Path("results"),
                      help="folder of the CSVs and compare.png (default results)")
    return parser


def scenario_from_args(args: argparse.Namespace):
    """The Scenario of parsed arguments (preset, then explicit flags)."""
    overrides = {k: getattr(args, k, None) for k in
                 ("controller", "theta1_0", "theta2_0", "omega1_0", "omega2_0", "theta1_ref",
                  "param_error", *gain_names(), "t_end", "step")}
    return make_scenario(args.preset, plant=dict(args.plant), **overrides)


def main(argv: list[str] | None = None) -> int:
    from .plant import PlantError
    from .results import ResultFileError

    try:
        args = build_parser().parse_args(argv)
        scenario = scenario_from_args(args)
        if args.backend == "fmu" and not args.fmu.is_file():
            raise UsageError(f"FMU not found: {args.fmu} (build it with 'make fmu')")
        if args.command == "run":
            from .runner import run_to_csv
            out = args.out or Path("results") / f"{scenario.controller.value}.csv"
            return run_to_csv(scenario, out, backend=args.backend, fmu=args.fmu)
        from .compare import compare
        return compare(scenario, args.out_dir, backend=args.backend, fmu=args.fmu)
    except (UsageError, ScenarioError, ResultFileError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except PlantError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
