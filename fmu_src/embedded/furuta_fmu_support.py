"""What the project's two pythonfmu (FMI 2.0) slaves share: variable registration.

Embedded in both FMI 2.0 FMUs; standard library and pythonfmu only.  The slaves'
classes still derive from ``Fmi2Slave`` directly, as pythonfmu's loader
expects, and call these helpers.  The refusal rules that do not depend on the
FMI version are in :mod:`furuta_fmu_common`.
"""

from __future__ import annotations

import ctypes

from pythonfmu import DefaultExperiment, Real

#: The paper's run: 0 s to 10 s at the controller's 100 Hz.
DEFAULT_EXPERIMENT = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)



def register_real(slave, name: str, value, unit: str, description: str, **kwargs) -> None:
    """Set ``slave.<name> = value``, record its unit and register it as a Real.

    pythonfmu's Real has no unit: ``slave.units`` is what the build step
    writes into the modelDescription.
    """
    setattr(slave, name, value)
    slave.units[name] = unit
    slave.register_variable(Real(name, description=f"{description} [{unit}]", **kwargs))


def offset_find_class_decref(module_globals: dict) -> None:
    """Give the slave module's dict the reference that pythonfmu 0.7 takes from it.

    For every instance, pythonfmu's ``findClass`` (PySlaveInstance.cpp) executes
    the slave module's code again in the module's dict and then calls
    ``Py_DECREF`` on that dict, a *borrowed* reference (``PyModule_GetDict``).
    Each instantiation leaves the dict's count one short of its references;
    when the count reaches zero the dict is freed while still in use, and
    the host dies, typically at exit with glibc's "free(): corrupted unsorted
    chunks" (seen in sweeps' Dask workers and after a thread that instantiated
    the FMU imported scipy).  Called at module level of each FMI 2.0 slave, so
    it runs exactly once per execution of the module's code: once per
    ``findClass`` (offsetting its DECREF) and once at the first import (one
    reference more than needed: the dict lives as long as the module anyway).
    """
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(module_globals))
