"""Build the FMI 3.0 plant with pythonfmu3: ``python -m fmu_src.packaging.build_fmi3 [--dest DIR]``.

``FurutaPendulum.fmu`` (default ``build/fmi3/``): one FMU with both
``<CoSimulation>`` and ``<ModelExchange>``, embedding its slave
(``furuta_pendulum_fmi3_slave``), ``furuta_fmu_common`` and ``furuta_model``
(renamed per build by :mod:`fmu_src.packaging.isolate`), with the native loader
of :mod:`fmu_src.packaging.native_loader` in front of its linux binary.

The build runs in three stages, in a temporary folder next to the target:

1. pythonfmu3 builds the archive;
2. :data:`POST_STEPS` run on it in order, each ``step(fmu_path)`` changing
   the archive in place (the first completes the modelDescription; a step
   that changes the binaries or the embedded modules is appended to the list);
   then the instantiation token is derived from the final content;
3. the archive is renamed to the target: an interrupted build leaves no
   half-written FMU under the final name.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from pythonfmu3 import FmuBuilder

from furuta_model import INPUT_INFO, STATE_INFO, PendulumParameters, dynamics

from .complete_fmi3 import complete_fmi3_fmu, stamp_content_token
from .isolate import isolate_modules
from .native_loader import install_loader

ROOT = Path(__file__).resolve().parents[2]
EMBEDDED = ROOT / "fmu_src" / "embedded"   # what the FMUs embed
SLAVE = EMBEDDED / "furuta_pendulum_fmi3_slave.py"
PROJECT_FILES = (EMBEDDED / "furuta_model", EMBEDDED / "furuta_fmu_common.py")
MODEL_IDENTIFIER = "FurutaPendulum"
#: pythonfmu3's options of both interfaces.  needsCompletedIntegratorStep and
#: canHandleVariableCommunicationStepSize are given because pythonfmu3 0.3.4
#: otherwise writes the value of its last common option into them.
OPTIONS = dict(canGetAndSetFMUState=True, canSerializeFMUState=True,
               needsCompletedIntegratorStep=False, canHandleVariableCommunicationStepSize=True)
STATES = tuple(STATE_INFO)


def derivative_dependencies() -> dict[str, list[str]]:
    """States and inputs each state derivative depends on, found from the model itself.

    Each state and the input is perturbed at a generic point of
    :func:`furuta_model.dynamics`; a derivative that changes depends on it.
    A generic point (no zero angle or rate) avoids dependencies hidden by a
    zero factor, e.g. sin(theta2) = 0.
    """
    p = PendulumParameters()
    x = (0.3, 0.7, -1.1, 0.9)
    tau = 0.2
    base = dynamics(x, tau, p)
    deps = {f"der({s})": [] for s in STATES}
    for j, name in enumerate((*STATES, *INPUT_INFO)):
        xp, taup = list(x), tau
        if j < len(STATES):
            xp[j] += 0.1
        else:
            taup += 0.1
        for i, (a, b) in enumerate(zip(base, dynamics(xp, taup, p))):
            if a != b:
                deps[f"der({STATES[i]})"].append(name)
    return deps


def model_structure() -> tuple[dict, dict]:
    """(dependencies, initial dependencies) of the plant's ModelStructure.

    The outputs are the continuous states themselves: each depends on its own
    state only, not on ``tau`` (no direct feedthrough), and its initial value
    on its ``*_0`` parameter.  The derivatives' initial values depend on the
    parameters too: they keep no list (everything).
    """
    dependencies = {name: [name] for name in STATES}
    dependencies.update(derivative_dependencies())
    return dependencies, {name: [f"{name}_0"] for name in STATES}


def complete_model_description(fmu: Path) -> None:
    """Post-processing step: the ModelStructure dependencies, the units checked."""
    complete_fmi3_fmu(fmu, *model_structure())


def install_native_loader(fmu: Path) -> None:
    """Post-processing step: the native loader in front of ``binaries/x86_64-linux``."""
    install_loader(fmu, MODEL_IDENTIFIER, fmi=3)


#: Steps applied to the built archive, in order, before its token is stamped
#: and it is moved into place: as for the FMI 2.0 FMUs, every embedded module
#: gets a per-build name and the linux binary the native loader.
POST_STEPS = [complete_model_description, isolate_modules, install_native_loader]


def build(dest: Path) -> Path:
    """Build ``FurutaPendulum.fmu`` (FMI 3.0) into the folder ``dest`` and return its path."""
    dest.mkdir(parents=True, exist_ok=True)
    target = dest / f"{MODEL_IDENTIFIER}.fmu"
    with tempfile.TemporaryDirectory(dir=dest, prefix=".build-fmi3-") as tmp:
        built = Path(FmuBuilder.build_FMU(SLAVE, dest=tmp, project_files=list(PROJECT_FILES),
                                          **OPTIONS))
        if built.name != target.name:
            raise RuntimeError(f"pythonfmu3 built {built.name}, expected {target.name}")
        for step in POST_STEPS:
            step(built)
        stamp_content_token(built)
        built.replace(target)
    return target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", type=Path, default=Path("build") / "fmi3",
                        help="output folder (default: build/fmi3)")
    args = parser.parse_args(argv)
    print(build(args.dest))
    return 0


if __name__ == "__main__":
    sys.exit(main())
