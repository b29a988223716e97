"""Build the project's FMUs with pythonfmu: ``python -m fmu_src.packaging.build [--dest DIR]``.

* ``FurutaPendulum.fmu``: the plant; embeds its slave and ``furuta_model``.
* ``SmcAnnController.fmu``: the controller; embeds its slave, ``controllers``
  and ``furuta_model`` (the controller's internal model).

Everything embedded uses only the standard library, so the FMUs run in any
Python 3.10+ that can load pythonfmu's binary.  After pythonfmu, each FMU is
rewritten in three steps:

1. :mod:`fmu_src.packaging.isolate`: every embedded module gets a name unique
   to the build, so FMUs never share modules with each other or the host;
2. :mod:`fmu_src.packaging.native_loader`: the linux64 binary becomes a loader
   that finds a CPython by itself, so native FMI tools need no set-up;
3. :mod:`fmu_src.packaging.annotate`: the modelDescription is completed (units,
   dependencies, content GUID: last, as it hashes the final content).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from pythonfmu import FmuBuilder

from .annotate import annotate_fmu
from .isolate import isolate_modules
from .native_loader import install_loader
from furuta_model import INPUT_INFO, STATE_INFO, UNIT_DEFINITIONS

ROOT = Path(__file__).resolve().parents[2]
EMBEDDED = ROOT / "fmu_src" / "embedded"   # what the FMUs embed


@dataclass(frozen=True)
class FmuRecipe:
    """What one FMU is built from."""

    slave_module: str            #: module of the Fmi2Slave subclass, in fmu_src/embedded/
    class_name: str              #: its class; also the model identifier and file name
    packages: tuple              #: packages and modules embedded in resources/
    direct_dependencies: dict    #: output name -> inputs it depends on directly
    initial_dependencies: dict   #: calculated output -> what its initial value depends on


STATES = tuple(STATE_INFO)
# What both FMI 2.0 slaves share: pythonfmu helpers and the version-independent refusals.
SUPPORT = (EMBEDDED / "furuta_fmu_support.py", EMBEDDED / "furuta_fmu_common.py")
RECIPES = (
    # The plant's outputs are its states: they depend on no input directly.
    # Their initial values are the initial-state parameters.
    FmuRecipe("furuta_pendulum_slave", "FurutaPendulum", (EMBEDDED / "furuta_model", *SUPPORT),
              {name: [] for name in STATES}, {name: [f"{name}_0"] for name in STATES}),
    # The controller's outputs are functions of the measured state.
    FmuRecipe("smc_ann_controller_slave", "SmcAnnController",
              (ROOT / "controllers", EMBEDDED / "furuta_model", *SUPPORT),
              {name: list(STATES) for name in ("tau", "s", "d_hat", "kappa")}, {}),
)
assert set(INPUT_INFO) == {"tau"}


def build(recipe: FmuRecipe, dest: Path) -> Path:
    """Build the FMU of ``recipe`` into the folder ``dest`` and return its path."""
    dest.mkdir(parents=True, exist_ok=True)
    target = dest / f"{recipe.class_name}.fmu"
    # Build next to the target and rename: an interrupted build leaves no
    # half-written FMU under the final name.
    with tempfile.TemporaryDirectory(dir=dest, prefix=".build-") as tmp:
        built = FmuBuilder.build_FMU(EMBEDDED / f"{recipe.slave_module}.py",
                                     dest=Path(tmp) / target.name,
                                     project_files=list(recipe.packages),
                                     canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        isolate_modules(Path(built))
        install_loader(Path(built), recipe.class_name, fmi=2)
        slave_class = getattr(importlib.import_module(recipe.slave_module), recipe.class_name)
        slave = slave_class(instance_name="build")
        annotate_fmu(Path(built), slave.units, UNIT_DEFINITIONS, recipe.direct_dependencies,
                     recipe.initial_dependencies)
        Path(built).replace(target)
    return target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", type=Path, default=Path("build"),
                        help="output folder (default: build)")
    parser.add_argument("--only", choices=[r.class_name for r in RECIPES], action="append",
                        help="build only this FMU (repeatable; default: all)")
    args = parser.parse_args(argv)
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))  # the controllers package, when not installed
    for recipe in RECIPES:
        if not args.only or recipe.class_name in args.only:
            print(build(recipe, args.dest))
    return 0


if __name__ == "__main__":
    sys.exit(main())
