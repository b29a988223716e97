"""Command line of the cross-check: ``python -m fmu_src.packaging.crosscheck``.

Exit status
-----------
0  the bundle was written and passed its check (or ``--check`` passed)
1  it failed the check (one line per problem on stderr; no bundle is left at
   the destination, as make's ``.DELETE_ON_ERROR`` would do), or the FMU is
   missing or unreadable
2  usage error (one line on stderr)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.distribution import one_line_for_missing_extras

from .bundle import build_bundle
from .check import check_bundle
from .reference import BundleError

EXIT_PASS, EXIT_FAIL, EXIT_USAGE = 0, 1, 2

#: The project's build folder, beside the sources whatever the working directory
#: (where the master looks for the FMU too: cosim.plant.plant_fmu).
_BUILD = Path(__file__).resolve().parents[3] / "build"
DEFAULT_FMU = _BUILD / "FurutaPendulum.fmu"
DEFAULT_OUT = _BUILD / "cross-check"


class UsageError(ValueError):
    """Bad command-line input."""


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2."""

    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="python -m fmu_src.packaging.crosscheck",
        description="Write the FMI cross-check bundle of the plant FMU and "
        "check it as the cross-check does.",
    )
    parser.add_argument(
        "--fmu", type=Path, default=DEFAULT_FMU, help=f"plant FMU (default {DEFAULT_FMU})"
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT,
        help=f"root of the fmus/ tree (default {DEFAULT_OUT})",
    )
    parser.add_argument(
        "--type",
        choices=("cs", "me"),
        default="cs",
        dest="fmi_type",
        help="interface of the bundle: cs (Co-Simulation, default) or me "
        "(Model Exchange: the FMI 3.0 plant, the native editions)",
    )
    parser.add_argument(
        "--check",
        type=Path,
        metavar="MODEL_DIR",
        help="only check an existing bundle folder "
        "(.../fmus/<2.0|3.0>/<cs|me>/<platform>/<tool>/<version>/<model>)",
    )
    return parser


@one_line_for_missing_extras
def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        if args.check is not None:
            if not args.check.is_dir():
                raise UsageError(f"bundle folder not found: {args.check}")
            verdict = check_bundle(args.check)
        else:
            verdict = build_bundle(args.fmu, args.out, args.fmi_type)
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BundleError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAIL
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    print(verdict.summary(), file=sys.stdout if verdict.passed else sys.stderr)
    return EXIT_PASS if verdict.passed else EXIT_FAIL
