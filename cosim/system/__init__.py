"""The closed loop as a system of FMUs: its description, its SSP and OSP files, a master to run it.

May import :mod:`cosim` (its config, FMU drivers, the master's loop and rules, and
variables), the standard library and fmpy through :mod:`cosim.fmu`.

Split the way fmpy splits its SSP support (``ssp/ssd.py``, the files, from
``ssp/simulation.py``, running them):

===========================  ==================================================
:mod:`.description`          :class:`SystemDescription` and
                             :func:`closed_loop_system` of a scenario
:mod:`.ssd`                  SSP 1.0 archives: :func:`write_ssp`, :func:`read_ssp`
:mod:`.osp`                  libcosim's ``OspSystemStructure.xml``: :func:`write_osp`
:mod:`.simulation`           the fixed-step master: :func:`run_system`,
                             :func:`run_ssp`, Gauss-Seidel or Jacobi
===========================  ==================================================

``python -m cosim.system [--dest build] [--preset demo]`` writes the system
files of a preset (``make fmu`` does).
"""

from __future__ import annotations

from pathlib import Path

from cosim.fmu import FmuError

from .description import (
    CONTROLLER_FMU,
    PLANT_FMU,
    SYSTEM_NAME,
    Component,
    Connection,
    SystemDescription,
    SystemFileError,
    closed_loop_system,
)
from .osp import write_osp
from .simulation import COUPLINGS, run_ssp, run_system
from .ssd import DEFAULT_PARAMETER_SET, read_ssp, write_ssp


def build_system_files(
    scenario, fmu_dir: Path, dest: Path, parameter_set: str = DEFAULT_PARAMETER_SET
) -> tuple[Path, Path]:
    """Write ``dest/FurutaClosedLoop.ssp`` and ``dest/FurutaClosedLoop/OspSystemStructure.xml``.

    ``parameter_set`` names the SSP file's parameter set (the scenario's name).
    """
    desc = closed_loop_system(scenario)
    ssp = write_ssp(desc, fmu_dir, Path(dest) / f"{SYSTEM_NAME}.ssp", parameter_set)
    osp = write_osp(desc, fmu_dir, Path(dest) / SYSTEM_NAME)
    return ssp, osp


__all__ = [
    "COUPLINGS",
    "CONTROLLER_FMU",
    "Component",
    "Connection",
    "DEFAULT_PARAMETER_SET",
    "FmuError",
    "PLANT_FMU",
    "SYSTEM_NAME",
    "SystemDescription",
    "SystemFileError",
    "build_system_files",
    "closed_loop_system",
    "read_ssp",
    "run_ssp",
    "run_system",
    "write_osp",
    "write_ssp",
]
