"""One FMI 2.0 or 3.0 instance through fmpy, for the project's masters.

May import fmpy (inside functions: ``import cosim.fmu`` does not load it), the
FMI framework's interface names (:mod:`furuta_fmi.variables`) and the standard
library; :mod:`.common` holds what both versions share,
:mod:`.fmi2` and :mod:`.fmi3` the instance of each.

:class:`FmuInstance` extracts an FMU, instantiates it with a logger that
forwards the FMU's messages, and offers what a fixed-step master needs:
start values and initialization, fast real-valued ports (preallocated ctypes
arrays and the raw FMI functions: a communication step costs a few C calls),
``doStep``, ``fmi2Reset`` and a ``close`` that always frees the instance.

An FMU is read and extracted once per process, whatever number of instances
are made of it (by content: a rebuilt FMU at the same path is a new entry):
the instances share the model description and one extracted folder, which
:func:`release_extracted` deletes (called at exit, and by long-lived processes
such as sweep workers when they free their instances).

The project's FMUs never raise inside their slaves; they refuse a call by a
message at status ``error`` (and fmi2Discard from doStep).  This class turns
such a refusal into :class:`FmuError`, so a discard returned to the caller
means only that the step could not be computed (a numerical divergence).

:class:`Fmu3Instance` does the same for FMI 3.0 (Co-Simulation, or Model
Exchange for :mod:`cosim.plant.model_exchange`); :func:`open_instance` picks the
class from the ``fmiVersion`` the FMU declares.
"""

from __future__ import annotations

from .common import (
    FmuError,
    RealPort,
    fmi_version,
    model_description,
    release_extracted,
    stderr_log,
)
from .fmi2 import FmuInstance
from .fmi3 import Float64Port, Fmu3Instance


def open_instance(fmu_path, instance_name: str, log=stderr_log, required=()):
    """A Co-Simulation instance of the FMU at ``fmu_path``, for the FMI version it declares.

    :class:`FmuInstance` for FMI 2.0, :class:`Fmu3Instance` for FMI 3.0; both
    offer the same methods.
    """
    version = fmi_version(fmu_path)
    if version == "2.0":
        return FmuInstance(fmu_path, instance_name, log, required)
    if version.startswith("3."):
        return Fmu3Instance(fmu_path, instance_name, log, required)
    raise FmuError(f"{fmu_path}: FMI version {version} is not supported (2.0 or 3.0)")


__all__ = [
    "Float64Port",
    "Fmu3Instance",
    "FmuError",
    "FmuInstance",
    "RealPort",
    "fmi_version",
    "model_description",
    "open_instance",
    "release_extracted",
    "stderr_log",
]
