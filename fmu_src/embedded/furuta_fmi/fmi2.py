"""FMI 2.0 Co-Simulation through pythonfmu 0.7: a slave made from a variable table.

A model's FMI 2.0 slave is ``class Model(ModelBehaviour, TableSlave)``: this
class registers the variables of the model's :class:`~furuta_fmi.variables.VariableTable`
(``TABLE``) and keeps the time and the FMU state; the rules every model shares
are :class:`furuta_fmi.slave.SlaveCore`'s.  The model (a class of
``fmu_src/embedded/furuta_fmus/<Model>/model.py``) says what initialization and a step do,
through the hooks of :class:`furuta_fmi.slave.CoSimulationHooks` (the contract,
checked when a slave class is made).

No method raises.  pythonfmu 0.7 answers a Python exception with fmi2Fatal
*and* releases the slave's Python objects twice (once in its exception
handler, again when the instance is freed), which corrupts the host
interpreter's heap: later garbage collections crash the host.  A refusal is
therefore a log message at status error plus, in doStep, a False return
(fmi2Discard).
"""

from __future__ import annotations

import ctypes
import math

from pythonfmu import (
    Boolean,
    DefaultExperiment,
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    String,
)
from pythonfmu.enums import Fmi2Status

from . import AUTHOR, LICENSE
from .lifecycle import NOTHING_SET, Lifecycle, set_problem
from .slave import CoSimulationHooks, SlaveCore
from .variables import CO_SIMULATION, INTEGER

_TYPES = {"Real": Real, INTEGER: Integer}
_INITIAL = {
    "exact": Fmi2Initial.exact,
    "approx": Fmi2Initial.approx,
    "calculated": Fmi2Initial.calculated,
}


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


def default_experiment(table) -> DefaultExperiment:
    """The table's (start, stop, step) as pythonfmu's DefaultExperiment."""
    start, stop, step = table.default_experiment
    return DefaultExperiment(start_time=start, stop_time=stop, step_size=step)


class RefusingAccess:
    """fmi2Get*/fmi2Set* that refuse a wrong value reference instead of raising.

    pythonfmu's ``Fmi2Slave`` raises ``KeyError``/``TypeError`` for a value
    reference it does not know or of another type; pythonfmu 0.7 answers an
    exception with fmi2Fatal and releases the slave's objects twice (once
    now, again in fmi2FreeInstance), which corrupts the host's heap.  A slave
    that lists this class before ``Fmi2Slave`` logs the problem at status
    error instead and leaves everything as it was (a get returns neutral
    values: NaN, 0, False, "").  A set of an output, or of a fixed parameter
    after initialization (pythonfmu takes both), is refused the same way.
    """

    def _access_problem(self, vrs, kind) -> str:
        unknown = [vr for vr in vrs if vr not in self.vars]
        if unknown:  # as the FMI 3.0 adapter says it
            return f"unknown value references {unknown}"
        for vr in vrs:
            var = self.vars[vr]
            if not isinstance(var, kind):
                return f"valueReference {vr} is {var.name}, not a {kind.__name__} variable"
        return ""

    def _refuse(self, call: str, problem: str) -> None:
        self.log(f"{call} refused: {problem}", Fmi2Status.error)

    def _accepted(self) -> dict:
        """The value references each call takes without a refusal, as sets, so that a
        call that is taken (every call of a correct host) costs one subset test:
        ``(kind, None)`` for a get of ``kind``, ``(kind, before_initialization)`` for a
        set.  Made at the first get or set, once the variables are registered; the
        reasons of a refusal are then found by :meth:`_access_problem` and
        :meth:`_set_problem`, which these sets summarize."""
        try:
            return self.__accepted
        except AttributeError:
            pass
        accepted = {}
        for kind in (Real, Integer, Boolean, String):
            of_kind = {vr: var for vr, var in self.vars.items() if isinstance(var, kind)}
            accepted[kind, None] = frozenset(of_kind)
            for before in (True, False):
                accepted[kind, before] = frozenset(
                    vr
                    for vr, var in of_kind.items()
                    if not set_problem(var.name, var.causality.name, before)
                )
        self.__accepted = accepted
        return accepted

    def _get(self, call: str, vrs, kind, neutral, get):
        if self._accepted()[kind, None].issuperset(vrs):
            return get(vrs)
        self._refuse(call, self._access_problem(vrs, kind))
        return [neutral] * len(vrs)

    def _set_problem(self, vrs) -> str:
        """Why a set is refused beyond the access: a variable FMI does not let a master set
        (an output), or a fixed parameter once initialization has ended (pythonfmu would
        take it, the model would keep the old value in force), as every edition refuses."""
        for vr in vrs:
            var = self.vars[vr]
            problem = set_problem(
                var.name, var.causality.name, self.lifecycle.before_initialization
            )
            if problem:
                return problem
        return ""

    def _set(self, call: str, vrs, values, kind, set_) -> None:
        if self._accepted()[kind, self.lifecycle.before_initialization].issuperset(vrs):
            set_(vrs, values)
            return
        problem = self._access_problem(vrs, kind) or self._set_problem(vrs)
        self._refuse(call, problem + NOTHING_SET)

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


class TableSlave(SlaveCore, RefusingAccess, Fmi2Slave):
    """An FMI 2.0 Co-Simulation slave whose variables are those of ``TABLE``.

    A subclass sets ``TABLE`` and the class attribute ``description``
    (pythonfmu reads it from the class), and implements the model hooks
    (:class:`furuta_fmi.slave.CoSimulationHooks`); the rules are
    :class:`furuta_fmi.slave.SlaveCore`'s.
    """

    HOOKS = CoSimulationHooks

    author = AUTHOR
    license = LICENSE

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = default_experiment(self.TABLE)
        for var in self.TABLE.edition(2, (CO_SIMULATION,)):
            setattr(self, var.name, self.start_value(var.name))
            kwargs = dict(
                causality=Fmi2Causality[var.causality], variability=Fmi2Variability[var.variability]
            )
            if var.initial is not None:
                kwargs["initial"] = _INITIAL[var.initial]
            setter = self.variable_setter(var.name)
            if var.initializes is not None:
                setter = self.initial_value_setter(var.name, var.initializes, setter)
            if setter is not None:
                kwargs["setter"] = setter
            getter = self.variable_getter(var.name)
            if getter is not None:
                kwargs["getter"] = getter
            self.register_variable(
                _TYPES[var.type](var.name, description=var.documented_description, **kwargs)
            )
        self.lifecycle = Lifecycle.INSTANTIATED
        self._time = 0.0

    @property
    def own_time(self) -> float:
        """The FMU's time [s]: setupExperiment's start time, then the end of the last step."""
        return self._time

    def log_error(self, message: str) -> None:
        """Log ``message`` at status error (a refusal)."""
        self.log(message, Fmi2Status.error)

    def log_discard(self, message: str) -> None:
        """Log ``message`` at status discard (a step not taken)."""
        self.log(message, Fmi2Status.discard)

    def log_warning(self, message: str) -> None:
        """Log ``message`` at status warning (an answer the host should look at)."""
        self.log(message, Fmi2Status.warning)

    # -- FMI calls ---------------------------------------------------------------

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = float(start_time)

    def do_step(self, current_time, step_size):
        if not self.take_step(current_time, step_size):
            return False
        self._time = current_time + step_size
        return True

    # -- FMU state: the registered variables, the time, the lifecycle, the model's own

    def _get_fmu_state(self):
        return {**super()._get_fmu_state(), "_time": self._time, **self.core_state()}

    def _set_fmu_state(self, state):
        # pythonfmu sets the variables back, and every other entry (the time) as an
        # attribute of its name.
        state = self.restore_core_state(state)
        super()._set_fmu_state(state)
        self.finish_restore()


__all__ = ["RefusingAccess", "TableSlave", "default_experiment", "offset_find_class_decref"]
