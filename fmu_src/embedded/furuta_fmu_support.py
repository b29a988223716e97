"""What the project's two pythonfmu (FMI 2.0) slaves share: variable registration.

Embedded in both FMI 2.0 FMUs; standard library and pythonfmu only.  The slaves'
classes still derive from ``Fmi2Slave`` directly, as pythonfmu's loader
expects, and call these helpers.  The refusal rules that do not depend on the
FMI version are in :mod:`furuta_fmu_common`.
"""

from __future__ import annotations

import ctypes
import math

from pythonfmu import Boolean, DefaultExperiment, Integer, Real, String
from pythonfmu.enums import Fmi2Status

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


class RefusingAccess:
    """fmi2Get*/fmi2Set* that refuse a wrong value reference instead of raising.

    pythonfmu's ``Fmi2Slave`` raises ``KeyError``/``TypeError`` for a value
    reference it does not know or of another type; pythonfmu 0.7 answers an
    exception with fmi2Fatal and releases the slave's objects twice (once
    now, again in fmi2FreeInstance), which corrupts the host's heap.  A slave
    that lists this class before ``Fmi2Slave`` logs the problem at status
    error instead and leaves everything as it was (a get returns neutral
    values: NaN, 0, False, "").
    """

    def _access_problem(self, vrs, kind) -> str:
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None:
                return f"no variable has valueReference {vr}"
            if not isinstance(var, kind):
                return (f"valueReference {vr} is {var.name}, not a {kind.__name__} "
                        f"variable")
        return ""

    def _refuse(self, call: str, problem: str) -> None:
        self.log(f"{call} refused: {problem}", Fmi2Status.error)

    def _get(self, call: str, vrs, kind, neutral, get):
        problem = self._access_problem(vrs, kind)
        if problem:
            self._refuse(call, problem)
            return [neutral] * len(vrs)
        return get(vrs)

    def _set(self, call: str, vrs, values, kind, set_) -> None:
        problem = self._access_problem(vrs, kind)
        if problem:
            self._refuse(call, problem)
            return
        set_(vrs, values)

    def get_real(self, vrs):
        return self._get("fmi2GetReal", vrs, Real, math.nan, super().get_real)

    def get_integer(self, vrs):
        return self._get("fmi2GetInteger", vrs, Integer, 0, super().get_integer)

    def get_boolean(self, vrs):
        return self._get("fmi2GetBoolean", vrs, Boolean, False, super().get_boolean)

    def get_string(self, vrs):
        return self._get("fmi2GetString", vrs, String, "", super().get_string)

    def set_real(self, vrs, values):
        self._set("fmi2SetReal", vrs, values, Real, super().set_real)

    def set_integer(self, vrs, values):
        self._set("fmi2SetInteger", vrs, values, Integer, super().set_integer)

    def set_boolean(self, vrs, values):
        self._set("fmi2SetBoolean", vrs, values, Boolean, super().set_boolean)

    def set_string(self, vrs, values):
        self._set("fmi2SetString", vrs, values, String, super().set_string)
