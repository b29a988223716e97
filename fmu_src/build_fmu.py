"""Build the project's FMUs with pythonfmu: ``python fmu_src/build_fmu.py [--dest DIR]``.

The plant FMU embeds the slave module and the ``furuta_model`` package; both
use only the standard library, so the FMU runs in any Python 3.10+ that can
load pythonfmu's binary.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from pythonfmu import FmuBuilder

from fmi_annotate import annotate_fmu
from furuta_model import UNIT_DEFINITIONS

HERE = Path(__file__).resolve().parent
PLANT_SLAVE = HERE / "furuta_pendulum_slave.py"
MODEL_PACKAGE = HERE / "furuta_model"


def build_plant(dest: Path) -> Path:
    """Build ``FurutaPendulum.fmu`` into the folder ``dest`` and return its path."""
    dest.mkdir(parents=True, exist_ok=True)
    target = dest / "FurutaPendulum.fmu"
    # Build next to the target and rename: an interrupted build leaves no
    # half-written FMU under the final name.
    with tempfile.TemporaryDirectory(dir=dest, prefix=".build-") as tmp:
        built = FmuBuilder.build_FMU(PLANT_SLAVE, dest=Path(tmp) / target.name,
                                     project_files=[MODEL_PACKAGE],
                                     canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        from furuta_pendulum_slave import FurutaPendulum

        slave = FurutaPendulum(instance_name="build")
        # The plant's outputs are its states: they depend on no input directly.
        outputs = [v.name for v in slave.vars.values() if v.causality.name == "output"]
        annotate_fmu(Path(built), slave.units, UNIT_DEFINITIONS,
                     {name: [] for name in outputs})
        Path(built).replace(target)
    return target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", type=Path, default=Path("build"),
                        help="output folder (default: build)")
    args = parser.parse_args(argv)
    print(build_plant(args.dest))
    return 0


if __name__ == "__main__":
    sys.exit(main())
