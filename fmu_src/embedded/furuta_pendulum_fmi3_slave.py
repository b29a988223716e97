"""pythonfmu3 slave of the damped Furuta pendulum: FMI 3.0 Co-Simulation and Model Exchange.

A thin adapter over :mod:`furuta_model`, like the FMI 2.0 slave
(``furuta_pendulum_slave``): the same variables (names, units, descriptions),
parameters generated from :class:`furuta_model.PendulumParameters`, the same
refusals (:mod:`furuta_fmu_common`).  One class offers both interfaces:

* Co-Simulation: ``doStep`` integrates :func:`furuta_model.advance`, the
  classic RK4 with ceil(H / 5 ms) substeps, exactly as the FMI 2.0 slave;
* Model Exchange: the continuous states theta1 theta2 omega1 omega2 and their
  derivatives ``der(theta1)`` ... from :func:`furuta_model.dynamics`; no
  event indicators (the model has no events).

The module has a project-unique name because pythonfmu3 loads it into its
host's ``sys.modules`` by that name.

How pythonfmu3 0.3.4 answers a Python exception (read in its C++ layer,
``PySlaveInstance.cpp``, and seen in ``tests/test_fmi3.py``): the FMI call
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

import math

from pythonfmu3 import (DefaultExperiment, Float64, Fmi3Causality, Fmi3Initial, Fmi3Slave,
                        Fmi3Status, Fmi3Variability, ModelExchange, Unit)

from furuta_fmu_common import (AUTHOR, LICENSE, NOT_INITIALIZED, read_setup, step_problem)
from furuta_model import (INPUT_INFO, STATE_INFO, UNIT_DEFINITIONS, ParameterError,
                          PendulumParameters, PendulumState, advance, dynamics,
                          parameter_info, parameter_names)

#: Default initial state [rad, rad, rad/s, rad/s], as in the FMI 2.0 plant.
DEFAULT_INITIAL_STATE = PendulumState(theta1=0.0, theta2=0.4, omega1=0.0, omega2=0.0)
#: Unit of each state derivative, in state-vector order.
DERIVATIVE_UNITS = ("rad/s", "rad/s", "rad/s2", "rad/s2")
_NAN = float("nan")


def derivative_name(state: str) -> str:
    """Name of the derivative of ``state`` in FMI 3's structured naming."""
    return f"der({state})"


class FurutaPendulum(Fmi3Slave, ModelExchange):
    """Damped Furuta pendulum, FMI 3.0: RK4 at 200 Hz in CS, its equations in ME."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author = AUTHOR
        self.license = LICENSE
        self.description = ("Damped Furuta (rotary inverted) pendulum, torque on the base; "
                            "Co-Simulation: fixed-step RK4 at 200 Hz inside each communication "
                            "step; Model Exchange: the continuous states and their derivatives")
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0,
                                                    step_size=0.01)
        #: Unit of every variable, by name: the units registered are the ones used.
        self.unit_of: dict[str, str] = {}
        # FMI 3 requires the independent variable; ME sets it (fmi3SetTime),
        # CS advances it in doStep.
        self.time = 0.0
        self._register("time", "s", "simulation time", causality=Fmi3Causality.independent,
                       variability=Fmi3Variability.continuous)
        for name in parameter_names():
            info = parameter_info(name)
            setattr(self, name, info["default"])
            self._register(name, info["unit"], f"{info['description']} ({info['symbol']})",
                           causality=Fmi3Causality.parameter,
                           variability=Fmi3Variability.fixed, start=info["default"])
        for name, value in zip(PendulumState._fields, DEFAULT_INITIAL_STATE):
            unit, meaning = STATE_INFO[name]
            setattr(self, f"{name}_0", value)
            self._register(f"{name}_0", unit, f"initial value of {meaning}",
                           causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed,
                           start=value, setter=self._initial_value_setter(name))
        unit, meaning = INPUT_INFO["tau"]
        self.tau = 0.0
        self._register("tau", unit, meaning, causality=Fmi3Causality.input,
                       variability=Fmi3Variability.continuous, start=0.0)
        self._state_vr = []
        for name, value in zip(PendulumState._fields, DEFAULT_INITIAL_STATE):
            unit, meaning = STATE_INFO[name]
            setattr(self, name, value)
            # calculated: in initialization mode the outputs follow the *_0
            # parameters just set, as in the FMI 2.0 plant.
            self._register(name, unit, meaning, causality=Fmi3Causality.output,
                           variability=Fmi3Variability.continuous,
                           initial=Fmi3Initial.calculated)
            self._state_vr.append(len(self.vars) - 1)
        self._derivative_vr = set()
        for i, (name, unit) in enumerate(zip(PendulumState._fields, DERIVATIVE_UNITS)):
            self._register(derivative_name(name), unit, f"time derivative of {name}",
                           causality=Fmi3Causality.local,
                           variability=Fmi3Variability.continuous,
                           derivative=self._state_vr[i],
                           getter=lambda i=i: self._derivatives()[i])
            self._derivative_vr.add(len(self.vars) - 1)
        self.register_units([Unit(u, **UNIT_DEFINITIONS[u])
                             for u in sorted(set(self.unit_of.values()))])
        # Value reference -> getter or setter, for the fast paths of get/set
        # (every step sets tau and reads the outputs).
        self._getters = {vr: v.getter for vr, v in self.vars.items()}
        settable = (Fmi3Causality.parameter, Fmi3Causality.input)
        self._setters_before_init = {vr: v.setter for vr, v in self.vars.items()
                                     if v.causality in settable}
        self._setters_after_init = {vr: v.setter for vr, v in self.vars.items()
                                    if v.causality is Fmi3Causality.input}
        self._params = PendulumParameters()
        # Why the instance refuses to step ("" when it does not).
        self._refusal = NOT_INITIALIZED
        # pythonfmu3 0.3.4 does not pass fmi3EnterInitializationMode's startTime
        # on: the first doStep after initialization sets the time.
        self._started = False

    def _register(self, name: str, unit: str, description: str, **kwargs) -> None:
        self.unit_of[name] = unit
        self.register_variable(Float64(name, unit=unit, description=f"{description} [{unit}]",
                                       **kwargs))

    def _initial_value_setter(self, name: str):
        """Setter of ``<name>_0`` that, before initialization ends, also sets the output."""
        def setter(value):
            setattr(self, f"{name}_0", value)
            if self._refusal == NOT_INITIALIZED:
                setattr(self, name, value)
        return setter

    # -- initialization and Co-Simulation ------------------------------------

    def exit_initialization_mode(self):
        try:
            self._params, x0 = read_setup(lambda n: getattr(self, n))
        except ParameterError as exc:
            self._refusal = f"initialization refused: {exc}"
            self.log(self._refusal, Fmi3Status.error)
            return
        self._refusal = ""
        self.theta1, self.theta2, self.omega1, self.omega2 = x0

    def do_step(self, current_time, step_size):
        own_time = self.time if self._started else current_time
        problem = self._refusal or step_problem(current_time, step_size, own_time, self.tau)
        if problem:
            self.log(f"doStep refused: {problem}", Fmi3Status.error)
            return False
        x = advance((self.theta1, self.theta2, self.omega1, self.omega2),
                    self.tau, self._params, step_size)
        if not all(math.isfinite(v) for v in x):
            self.log(f"state became non-finite in the step from t = {current_time!r} s "
                     f"(tau = {self.tau!r} N.m); step discarded, state kept", Fmi3Status.discard)
            return False
        self.theta1, self.theta2, self.omega1, self.omega2 = x
        self.time = current_time + step_size
        self._started = True
        return True

    # -- Model Exchange -------------------------------------------------------

    def get_continuous_states(self):
        return [self.theta1, self.theta2, self.omega1, self.omega2]

    def set_continuous_states(self, values):
        if len(values) != 4:
            self.log(f"fmi3SetContinuousStates refused: 4 states, got {len(values)} values",
                     Fmi3Status.error)
            return
        self.theta1, self.theta2, self.omega1, self.omega2 = values

    def get_number_of_continuous_states(self):
        return 4

    def get_continuous_state_derivatives(self):
        return self._derivatives()

    def _derivatives(self) -> list:
        """dx/dt at the current state and input; NaN (and a message) when refused."""
        if self._refusal == NOT_INITIALIZED:
            # Initialization mode: the derivatives are initial unknowns of the
            # parameters as they are now.
            try:
                params, _ = read_setup(lambda n: getattr(self, n))
            except ParameterError as exc:
                return self._refuse_derivatives(str(exc))
        elif self._refusal:
            return self._refuse_derivatives(self._refusal)
        else:
            params = self._params
        if not math.isfinite(self.tau):
            return self._refuse_derivatives(f"input tau must be finite, got {self.tau!r}")
        return list(dynamics((self.theta1, self.theta2, self.omega1, self.omega2),
                             self.tau, params))

    def _refuse_derivatives(self, problem: str) -> list:
        self.log(f"derivatives refused: {problem}", Fmi3Status.error)
        return [_NAN] * 4

    # -- typed access: refusals instead of pythonfmu3's exceptions -----------

    def get_float64(self, vrs):
        getters = self._getters
        if all(vr in getters for vr in vrs):
            return [float(getters[vr]()) for vr in vrs]
        self.log(f"fmi3GetFloat64 refused: {self._access_problem(vrs)}", Fmi3Status.error)
        return [_NAN] * len(vrs)

    def set_float64(self, vrs, values):
        setters = (self._setters_before_init if self._refusal == NOT_INITIALIZED
                   else self._setters_after_init)
        if len(vrs) == len(values) and all(vr in setters for vr in vrs):
            for vr, value in zip(vrs, values):
                setters[vr](value)
            return
        problem = self._access_problem(vrs) or self._set_problem(vrs, values)
        self.log(f"fmi3SetFloat64 refused: {problem}; nothing set", Fmi3Status.error)

    def _access_problem(self, vrs) -> str:
        unknown = [vr for vr in vrs if vr not in self.vars]
        return f"unknown value references {unknown}" if unknown else ""

    def _set_problem(self, vrs, values) -> str:
        if len(values) != len(vrs):
            return f"{len(vrs)} value references but {len(values)} values"
        for vr in vrs:
            var = self.vars[vr]
            if var.causality not in (Fmi3Causality.parameter, Fmi3Causality.input):
                return f"{var.name} ({var.causality.name}) cannot be set"
            if var.causality is Fmi3Causality.parameter and self._refusal != NOT_INITIALIZED:
                return f"{var.name} is a fixed parameter: it can be set before initialization ends"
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

    # -- FMU state: every variable that holds a value, plus the internal flags

    def _get_fmu_state(self):
        state = {v.name: v.getter() for vr, v in self.vars.items()
                 if vr not in self._derivative_vr}  # derivatives are computed, not state
        state["_refusal"] = self._refusal
        state["_started"] = self._started
        return state

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)  # sets names that are not variables as attributes
        if self._refusal:
            return
        try:
            self._params, _ = read_setup(lambda n: getattr(self, n))
        except ParameterError as exc:
            self._refusal = f"restored state has invalid parameters: {exc}"
            self.log(self._refusal, Fmi3Status.error)


__all__ = ["FurutaPendulum", "ParameterError", "derivative_name"]
