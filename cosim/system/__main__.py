"""``python -m cosim.system [--dest build] [--preset demo] [--plant-file FIT.json]``: the system
files of a preset, its plant optionally the fitted one of ``python -m cosim identify``.

They are written beside the FMUs of each edition: in ``DEST`` (the pythonfmu FMUs)
and in ``DEST/native`` (the native ones) when that folder holds both native FMUs
(with ``--out-dir OUT``: in ``OUT`` and ``OUT/native``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.config import make_scenario
from cosim.distribution import one_line_for_missing_extras

from . import CONTROLLER_FMU, PLANT_FMU, build_system_files

#: The folder under ``--dest`` of the native edition's FMUs and system files.
NATIVE = "native"


@one_line_for_missing_extras
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m cosim.system",
        description="Write the SSP and OSP system files of a preset beside the plant and "
        "controller FMUs.",
    )
    parser.add_argument(
        "--dest",
        type=Path,
        default=Path("build"),
        help="folder with the two FMUs; the system files go there too, "
        f"and into DEST/{NATIVE} when it holds the native FMUs",
    )
    parser.add_argument(
        "--preset",
        default="demo",
        help="scenario of the parameter values; also the name of the SSP file's parameter set",
    )
    parser.add_argument(
        "--plant-file",
        type=Path,
        default=None,
        metavar="FIT.json",
        help="the plant's parameters from a fit; the parameter set is then "
        "named after the file (its stem)",
    )
    parser.add_argument(
        "--out-dir",
        type=Path,
        default=None,
        help="folder of the system files (default: --dest; the native ones in OUT/native)",
    )
    args = parser.parse_args(argv)
    native = args.dest / NATIVE
    folders = [args.dest]
    if all((native / fmu).is_file() for fmu in (PLANT_FMU, CONTROLLER_FMU)):
        folders.append(native)
    try:
        plant, name = {}, args.preset
        if args.plant_file is not None:
            from cosim.identification import read_fit

            plant, name = read_fit(args.plant_file), args.plant_file.stem
        scenario = make_scenario(args.preset, plant=plant)
        out = args.out_dir or args.dest
        for folder in folders:
            target = out / folder.relative_to(args.dest)
            for path in build_system_files(scenario, folder, target, parameter_set=name):
                print(path)
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
