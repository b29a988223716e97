"""pythonfmu slave of the damped Furuta pendulum (FMI 2.0 Co-Simulation).

A thin adapter: it translates FMI calls into calls of :mod:`furuta_model`,
which holds the equations, the parameters and the integrator.  Variable names
are those of the modelDescription; parameters are generated from
:class:`furuta_model.PendulumParameters`.

The module has a project-unique name because pythonfmu loads it into its
host's ``sys.modules`` by that name.
"""

from __future__ import annotations

import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Status

from furuta_fmu_common import AUTHOR, LICENSE, NOT_INITIALIZED, read_setup, step_problem
from furuta_fmu_support import (DEFAULT_EXPERIMENT, RefusingAccess, offset_find_class_decref,
                                register_real)
from furuta_model import (INPUT_INFO, STATE_INFO, ParameterError, PendulumParameters,
                          PendulumState, advance, parameter_info, parameter_names)

# pythonfmu 0.7 takes a reference from this module's dict per instance: see
# furuta_fmu_support.offset_find_class_decref (runs with each execution of this code).
offset_find_class_decref(globals())

#: Default initial state of the FMU [rad, rad, rad/s, rad/s]: the paper's run
#: starts the pendulum at about 23 deg = 0.4 rad.
DEFAULT_INITIAL_STATE = PendulumState(theta1=0.0, theta2=0.4, omega1=0.0, omega2=0.0)


class FurutaPendulum(RefusingAccess, Fmi2Slave):
    """Damped Furuta pendulum with an internal 200 Hz classic RK4."""

    author = AUTHOR
    description = ("Damped Furuta (rotary inverted) pendulum, torque on the base; "
                   "fixed-step RK4 at 200 Hz inside each communication step")
    license = LICENSE
    default_experiment = DEFAULT_EXPERIMENT

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        #: Unit of every variable, by name (pythonfmu's Real has no unit; the
        #: build step writes these into the modelDescription).
        self.units: dict[str, str] = {}
        for name in parameter_names():
            info = parameter_info(name)
            self._register(name, info["default"], info["unit"],
                           f"{info['description']} ({info['symbol']})",
                           causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name, value in zip(PendulumState._fields, DEFAULT_INITIAL_STATE):
            unit, meaning = STATE_INFO[name]
            self._register(f"{name}_0", value, unit, f"initial value of {meaning}",
                           causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                           setter=self._initial_value_setter(name))
        unit, meaning = INPUT_INFO["tau"]
        self._register("tau", 0.0, unit, meaning, causality=Fmi2Causality.input,
                       variability=Fmi2Variability.continuous)
        for name, value in zip(PendulumState._fields, DEFAULT_INITIAL_STATE):
            unit, meaning = STATE_INFO[name]
            # calculated: in initialization mode the outputs follow the *_0
            # parameters just set (an importer that propagates initial values,
            # as libcosim does, must see the initial state, not a start value).
            self._register(name, value, unit, meaning, causality=Fmi2Causality.output,
                           variability=Fmi2Variability.continuous,
                           initial=Fmi2Initial.calculated)
        self._params = PendulumParameters()
        self._time = 0.0
        # Why the instance refuses to step ("" when it does not): set by a
        # refused initialization.
        self._refusal = NOT_INITIALIZED

    def _register(self, name: str, value: float, unit: str, description: str, **kwargs) -> None:
        register_real(self, name, value, unit, description, **kwargs)

    def _initial_value_setter(self, name: str):
        """Setter of ``<name>_0`` that, before initialization ends, also sets the output
        ``name`` (then its initial value).  A fixed parameter set later (FMI forbids
        it; pythonfmu does not stop it) changes neither the state nor the output."""
        def setter(value):
            setattr(self, f"{name}_0", value)
            if self._refusal == NOT_INITIALIZED:
                setattr(self, name, value)
        return setter

    # -- FMI calls ----------------------------------------------------------
    #
    # No method here raises.  pythonfmu 0.7 answers a Python exception with
    # fmi2Fatal *and* releases the slave's Python objects twice (once in its
    # exception handler, again when the instance is freed), which corrupts
    # the host interpreter's heap: later garbage collections crash the host.
    # A refusal is therefore a log message at status error plus, in doStep, a
    # False return (fmi2Discard).

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = float(start_time)

    def exit_initialization_mode(self):
        try:
            self._params, x0 = read_setup(lambda name: getattr(self, name))
        except ParameterError as exc:
            self._refusal = f"initialization refused: {exc}"
            self.log(self._refusal, Fmi2Status.error)
            return
        self._refusal = ""
        self._set_state(x0)

    def do_step(self, current_time, step_size):
        problem = self._refusal or self._check_step(current_time, step_size)
        if problem:
            self.log(f"doStep refused: {problem}", Fmi2Status.error)
            return False
        x = advance((self.theta1, self.theta2, self.omega1, self.omega2),
                    self.tau, self._params, step_size)
        if not all(math.isfinite(v) for v in x):
            self.log(f"state became non-finite in the step from t = {current_time!r} s "
                     f"(tau = {self.tau!r} N.m); step discarded, state kept", Fmi2Status.discard)
            return False
        self._set_state(x)
        self._time = current_time + step_size
        return True

    def _check_step(self, current_time, step_size) -> str:
        """Why doStep(current_time, step_size) cannot be taken ("" if it can)."""
        return step_problem(current_time, step_size, self._time, self.tau)

    # -- FMU state: the registered variables plus the internal time ---------

    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["_time"] = self._time
        state["_refusal"] = self._refusal
        return state

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)  # sets names that are not variables as attributes
        try:
            self._params = PendulumParameters(
                **{n: getattr(self, n) for n in parameter_names()})
        except ParameterError as exc:
            self._refusal = f"restored state has invalid parameters: {exc}"
            self.log(self._refusal, Fmi2Status.error)

    # -- helpers ------------------------------------------------------------

    def _set_state(self, x) -> None:
        self.theta1, self.theta2, self.omega1, self.omega2 = x


__all__ = ["FurutaPendulum", "ParameterError"]
