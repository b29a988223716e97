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

from pythonfmu import (DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Slave,
                       Fmi2Variability, Real)
from pythonfmu.enums import Fmi2Status

from furuta_model import (STATE_INFO, ParameterError, PendulumParameters,
                          PendulumState, advance, check_state, parameter_info,
                          parameter_names)

#: Default initial state of the FMU [rad, rad, rad/s, rad/s]: the paper's run
#: starts the pendulum at about 23 deg = 0.4 rad.
DEFAULT_INITIAL_STATE = PendulumState(theta1=0.0, theta2=0.4, omega1=0.0, omega2=0.0)

# currentCommunicationPoint must equal the FMU's own time; masters that compute
# t_k = t0 + k h differ from t_{k-1} + h by a few ulp, far below this relative
# tolerance, while a skipped or repeated step is off by a whole step.
_TIME_RELATIVE_TOLERANCE = 1e-9


class FurutaPendulum(Fmi2Slave):
    """Damped Furuta pendulum with an internal 200 Hz classic RK4."""

    author = "Furuta SMC+ANN co-simulation project"
    description = ("Damped Furuta (rotary inverted) pendulum, torque on the base; "
                   "fixed-step RK4 at 200 Hz inside each communication step")
    license = "MIT"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in parameter_names():
            info = parameter_info(name)
            setattr(self, name, info["default"])
            self.register_variable(Real(
                name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                description=f"{info['description']} ({info['symbol']}) [{info['unit']}]"))
        for name, value in zip(PendulumState._fields, DEFAULT_INITIAL_STATE):
            unit, meaning = STATE_INFO[name]
            setattr(self, f"{name}_0", value)
            self.register_variable(Real(
                f"{name}_0", causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed,
                description=f"initial value of {meaning} [{unit}]"))
        self.tau = 0.0
        self.register_variable(Real(
            "tau", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
            description="actuator torque tau on the base, held over each step [N.m]"))
        for name, value in zip(PendulumState._fields, DEFAULT_INITIAL_STATE):
            unit, meaning = STATE_INFO[name]
            setattr(self, name, value)
            self.register_variable(Real(
                name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                initial=Fmi2Initial.exact, description=f"{meaning} [{unit}]"))
        self._params = PendulumParameters()
        self._time = 0.0

    # -- FMI calls ----------------------------------------------------------

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = float(start_time)

    def exit_initialization_mode(self):
        # An exception here reaches the importer as an error naming the field.
        self._params = PendulumParameters(**{n: getattr(self, n) for n in parameter_names()})
        x0 = check_state(PendulumState(*(getattr(self, f"{n}_0") for n in PendulumState._fields)))
        self._set_state(x0)

    def do_step(self, current_time, step_size):
        if not (step_size > 0.0 and math.isfinite(step_size)):
            raise ValueError(f"communication step size must be finite and > 0, got {step_size!r}")
        tol = _TIME_RELATIVE_TOLERANCE * max(1.0, abs(self._time))
        if not abs(current_time - self._time) <= tol:
            raise ValueError(
                f"currentCommunicationPoint {current_time!r} s is not the FMU's time "
                f"{self._time!r} s (steps must be contiguous)")
        if not math.isfinite(self.tau):
            raise ValueError(f"input tau must be finite, got {self.tau!r}")
        x = advance((self.theta1, self.theta2, self.omega1, self.omega2),
                    self.tau, self._params, step_size)
        if not all(math.isfinite(v) for v in x):
            self.log(f"state became non-finite in the step from t = {current_time!r} s "
                     f"(tau = {self.tau!r} N.m); step discarded, state kept", Fmi2Status.discard)
            return False
        self._set_state(x)
        self._time = current_time + step_size
        return True

    # -- helpers ------------------------------------------------------------

    def _set_state(self, x) -> None:
        self.theta1, self.theta2, self.omega1, self.omega2 = x


__all__ = ["FurutaPendulum", "ParameterError"]
