"""FMI 3.0 Co-Simulation and Model Exchange through pythonfmu3 0.3.4, from a variable table.

A model's FMI 3.0 slave is ``class Model(ModelBehaviour, TableSlave3)``: the
model hooks of :class:`furuta_fmi.slave.ModelExchangeHooks` (those of the FMI 2.0
adapter plus, for Model Exchange, ``derivative_problem(before_initialization)``
and ``derivatives(params)``); the continuous states are the table's states that
have a derivative (:attr:`~furuta_fmi.variables.VariableTable.derivatives`),
in table order.

How pythonfmu3 0.3.4 answers a Python exception (read in its C++ layer,
``PySlaveInstance.cpp``, and seen in ``tests/framework/test_fmi3.py``): the FMI call
returns ``fmi3Fatal`` with the exception's repr as a fatal log message, but
first ``handle_py_exception`` releases the slave's class, instance and log
queue without clearing the pointers, and the instance's destructor
(``fmi3FreeInstance``) releases them again: the host's interpreter heap is
corrupted, as with pythonfmu 0.7.  In ``fmi3GetContinuousStateDerivatives``
it is worse: the error is printed and cleared before the handler runs, which
then reads the missing result list (a NULL pointer).  Hence no method here
raises: a refusal is a log message at status error and, in ``doStep``, a
False return (``fmi3Discard``); the typed get/set methods pythonfmu3 would
raise from (unknown value reference, wrong type, a variable that must not be
set) are overridden to refuse the same way.  Value lists returned to the C++
layer always have the requested length: it reads them with
``PyList_GetItem`` without a check.
"""

from __future__ import annotations

from pythonfmu3 import (
    DefaultExperiment,
    Float64,
    Fmi3Causality,
    Fmi3Initial,
    Fmi3Slave,
    Fmi3Status,
    Fmi3Variability,
    ModelExchange,
    Unit,
)

from . import AUTHOR, LICENSE
from .lifecycle import NOTHING_SET, Lifecycle, set_problem
from .slave import ModelExchangeHooks, SlaveCore
from .units import UNIT_DEFINITIONS
from .variables import INTERFACES, REAL, TableError

_NAN = float("nan")
_INITIAL = {
    "exact": Fmi3Initial.exact,
    "approx": Fmi3Initial.approx,
    "calculated": Fmi3Initial.calculated,
}


class TableSlave3(SlaveCore, Fmi3Slave, ModelExchange):
    """An FMI 3.0 slave (Co-Simulation and Model Exchange) whose variables are ``TABLE``'s."""

    HOOKS = ModelExchangeHooks

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        table = self.TABLE
        self.author = AUTHOR
        self.license = LICENSE
        self.description = table.description_for(INTERFACES)
        start, stop, step = table.default_experiment
        self.default_experiment = DefaultExperiment(
            start_time=start, stop_time=stop, step_size=step
        )
        vr_of = {}
        self._derivative_vr = set()
        for var in table.edition(3, INTERFACES):
            if var.type != REAL:
                raise TableError(f"{var.name}: the FMI 3.0 adapter has Float64 variables only")
            kwargs = dict(
                causality=Fmi3Causality[var.causality], variability=Fmi3Variability[var.variability]
            )
            if var.derivative_of is not None:
                i = len(self._derivative_vr)
                kwargs.update(
                    derivative=vr_of[var.derivative_of], getter=lambda i=i: self._derivatives()[i]
                )
            else:
                setattr(self, var.name, self.start_value(var.name))
                if var.causality in ("parameter", "input"):
                    kwargs["start"] = var.start
            if var.initial is not None:
                kwargs["initial"] = _INITIAL[var.initial]
            getter = self.variable_getter(var.name)
            if getter is not None:
                kwargs["getter"] = getter
            setter = self.variable_setter(var.name)
            if var.initializes is not None:
                setter = self.initial_value_setter(var.name, var.initializes, setter)
            if setter is not None:
                kwargs["setter"] = setter
            self.register_variable(
                Float64(var.name, unit=var.unit, description=var.documented_description, **kwargs)
            )
            vr_of[var.name] = len(self.vars) - 1
            if var.derivative_of is not None:
                self._derivative_vr.add(vr_of[var.name])
        self._states = tuple(table.derivatives)
        self.register_units(
            [
                Unit(u, **UNIT_DEFINITIONS[u])
                for u in sorted({v.unit for v in table.edition(3, INTERFACES)})
            ]
        )
        # Value reference -> getter or setter, for the fast paths of get/set
        # (every step sets the inputs and reads the outputs).
        self._getters = {vr: v.getter for vr, v in self.vars.items()}
        settable = (Fmi3Causality.parameter, Fmi3Causality.input)
        self._setters_before_init = {
            vr: v.setter for vr, v in self.vars.items() if v.causality in settable
        }
        self._setters_after_init = {
            vr: v.setter for vr, v in self.vars.items() if v.causality is Fmi3Causality.input
        }
        self.lifecycle = Lifecycle.INSTANTIATED
        # pythonfmu3 0.3.4 does not pass fmi3EnterInitializationMode's startTime
        # on: the first doStep after initialization sets the time.
        self._started = False
        self._step_from = 0.0

    def log_error(self, message: str) -> None:
        """Log ``message`` at status error (a refusal)."""
        self.log(message, Fmi3Status.error)

    def log_discard(self, message: str) -> None:
        """Log ``message`` at status discard (a step not taken)."""
        self.log(message, Fmi3Status.discard)

    def log_warning(self, message: str) -> None:
        """Log ``message`` at status warning (an answer the host should look at)."""
        self.log(message, Fmi3Status.warning)

    @property
    def own_time(self) -> float:
        """The FMU's time [s] (``time``); before the first step, doStep's
        currentCommunicationPoint (see ``_started``)."""
        return self.time if self._started else self._step_from

    # -- Co-Simulation -----------------------------------------------------------

    def do_step(self, current_time, step_size):
        self._step_from = current_time
        if not self.take_step(current_time, step_size):
            return False
        self.time = current_time + step_size
        self._started = True
        return True

    # -- Model Exchange -------------------------------------------------------

    def get_continuous_states(self):
        return [getattr(self, s) for s in self._states]

    def set_continuous_states(self, values):
        if len(values) != len(self._states):
            self.log(
                f"fmi3SetContinuousStates refused: {len(self._states)} states, got "
                f"{len(values)} values",
                Fmi3Status.error,
            )
            return
        for name, value in zip(self._states, values):
            setattr(self, name, value)

    def get_number_of_continuous_states(self):
        return len(self._states)

    def get_continuous_state_derivatives(self):
        return self._derivatives()

    def _derivatives(self) -> list:
        """dx/dt at the current state and input; NaN (and a message) when refused."""
        if self.lifecycle is Lifecycle.REFUSED:
            return self._refuse_derivatives(self.refusal)
        problem, params = self.derivative_problem(self.lifecycle.before_initialization)
        if problem:
            return self._refuse_derivatives(problem)
        return self.derivatives(params)

    def _refuse_derivatives(self, problem: str) -> list:
        self.log(f"derivatives refused: {problem}", Fmi3Status.error)
        return [_NAN] * len(self._states)

    # -- typed access: refusals instead of pythonfmu3's exceptions -----------

    def get_float64(self, vrs):
        getters = self._getters
        if all(vr in getters for vr in vrs):
            return [float(getters[vr]()) for vr in vrs]
        self.log(f"fmi3GetFloat64 refused: {self._access_problem(vrs)}", Fmi3Status.error)
        return [_NAN] * len(vrs)

    def set_float64(self, vrs, values):
        setters = (
            self._setters_before_init
            if self.lifecycle.before_initialization
            else self._setters_after_init
        )
        if len(vrs) == len(values) and all(vr in setters for vr in vrs):
            for vr, value in zip(vrs, values):
                setters[vr](value)
            return
        problem = self._access_problem(vrs) or self._set_problem(vrs, values)
        self.log(f"fmi3SetFloat64 refused: {problem}{NOTHING_SET}", Fmi3Status.error)

    def _access_problem(self, vrs) -> str:
        unknown = [vr for vr in vrs if vr not in self.vars]
        return f"unknown value references {unknown}" if unknown else ""

    def _set_problem(self, vrs, values) -> str:
        if len(values) != len(vrs):
            return f"{len(vrs)} value references but {len(values)} values"
        for vr in vrs:
            var = self.vars[vr]
            problem = set_problem(
                var.name, var.causality.name, self.lifecycle.before_initialization
            )
            if problem:
                return problem
        return ""

    def _refuse_type(self, what: str) -> None:
        self.log(f"{what} refused: the FMU has Float64 variables only", Fmi3Status.error)

    def _no_such_type(self, what: str, vrs, neutral):
        self._refuse_type(what)
        return [neutral] * len(vrs)

    def get_int32(self, vrs):
        return self._no_such_type("fmi3GetInt32", vrs, 0)

    def get_int64(self, vrs):
        return self._no_such_type("fmi3GetInt64", vrs, 0)

    def get_uint64(self, vrs):
        return self._no_such_type("fmi3GetUInt64", vrs, 0)

    def get_boolean(self, vrs):
        return self._no_such_type("fmi3GetBoolean", vrs, False)

    def get_string(self, vrs):
        return self._no_such_type("fmi3GetString", vrs, "")

    def set_int32(self, vrs, values):
        self._refuse_type("fmi3SetInt32")

    def set_int64(self, vrs, values):
        self._refuse_type("fmi3SetInt64")

    def set_uint64(self, vrs, values):
        self._refuse_type("fmi3SetUInt64")

    def set_boolean(self, vrs, values):
        self._refuse_type("fmi3SetBoolean")

    def set_string(self, vrs, values):
        self._refuse_type("fmi3SetString")

    # -- FMU state: every variable that holds a value, the lifecycle and flags

    def _get_fmu_state(self):
        state = {
            v.name: v.getter() for vr, v in self.vars.items() if vr not in self._derivative_vr
        }  # derivatives are computed, not state
        return {**state, "_started": self._started, **self.core_state()}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(self.restore_core_state(state))  # non-variables: attributes
        self.finish_restore()


__all__ = ["TableSlave3"]
