"""pythonfmu slave of the sliding mode controller (FMI 2.0 Co-Simulation).

A thin adapter around :class:`controllers.SlidingModeController`, the same
code the Python master uses; the controller's internal model is
:mod:`furuta_model` called with the ``*_hat`` parameters.

Sampled-data semantics
----------------------
* The outputs at t_k (``tau``, ``s``, ``d_hat``, ``kappa``) are a function of
  the inputs set at t_k and of the controller's state (the RBF weights):
  direct feedthrough, declared in the model structure.  They are computed
  when first read after an input changed.
* ``doStep(t_k, h)`` commits the state update computed at t_k (the adapted
  weights); the outputs then stay those of t_k until an input is set again.
* The sampling period is the communication step: ``sample_period`` (default
  0.01 s); doStep refuses any other step size, with a message.

Like the plant's slave, no method raises (pythonfmu 0.7 corrupts its host
after an exception in the slave): a refusal is a message at status error
and, in doStep, fmi2Discard.
"""

from __future__ import annotations

import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer
from pythonfmu.enums import Fmi2Status

from furuta_fmu_common import AUTHOR, LICENSE, time_problem
from furuta_fmu_support import (DEFAULT_EXPERIMENT, RefusingAccess, offset_find_class_decref,
                                register_real)
from controllers import (ControlOutput, ControllerError, ControllerGains, SingularControlError,
                         SlidingModeController, Variant, gain_info, gain_names)
from furuta_model import (STATE_INFO, UNCERTAIN_PARAMETERS, ParameterError,
                          PendulumParameters, PendulumState, parameter_info)

# pythonfmu 0.7 takes a reference from this module's dict per instance: see
# furuta_fmu_support.offset_find_class_decref (runs with each execution of this code).
offset_find_class_decref(globals())

#: Gain defaults of the FMU: those of the master's ``demo`` preset.
DEMO_GAINS = {"lambda_u": 3.0}
#: Relative error of the default ``*_hat`` parameters: the paper's +15 %.
DEFAULT_MODEL_ERROR = 0.15
#: Model parameters the controller needs, as ``<name>_hat`` variables.
MODEL_PARAMETERS = (*UNCERTAIN_PARAMETERS, "g")
OUTPUTS = {
    "tau": ("N.m", "torque on the base, Eq. (8)"),
    "s": ("rad", "sliding variable s, Eq. (3)"),
    "d_hat": ("rad/s", "RBF compensation term d_hat, Eq. (9)"),
    "kappa": ("rad/s", "switching gain kappa = zeta + delta + |d_hat|"),
}
# Step sizes within this relative tolerance of sample_period are accepted:
# masters that keep time in integer nanoseconds hand over steps a few ulp off.
_STEP_RELATIVE_TOLERANCE = 1e-9


class SmcAnnController(RefusingAccess, Fmi2Slave):
    """Sliding mode controller of the Furuta pendulum, with optional RBF compensator."""

    author = AUTHOR
    description = ("Sampled-data sliding mode controller (SMC, SMC+ANN) of the Furuta "
                   "pendulum; tau depends directly on the measured state")
    license = LICENSE
    default_experiment = DEFAULT_EXPERIMENT

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.units: dict[str, str] = {}
        self.variant = 2
        self.register_variable(Integer(
            "variant", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            description="controller variant: 0 smc-sgn, 1 smc-sat, 2 smc-ann"))
        for name in gain_names():
            info = gain_info(name)
            self._register(name, DEMO_GAINS.get(name, info["default"]), info["unit"],
                           info["description"], causality=Fmi2Causality.parameter,
                           variability=Fmi2Variability.fixed)
        self._register("theta1_ref", 0.0, "rad", "constant base set-point theta1_ref",
                       causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self._register("sample_period", 0.01, "s",
                       "sampling period = the only accepted communication step",
                       causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name in MODEL_PARAMETERS:
            info = parameter_info(name)
            factor = 1.0 if name == "g" else 1.0 + DEFAULT_MODEL_ERROR
            self._register(f"{name}_hat", info["default"] * factor, info["unit"],
                           f"controller's model of {info['description']} ({info['symbol']})",
                           causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name in PendulumState._fields:
            unit, meaning = STATE_INFO[name]
            self._register(name, 0.0, unit, f"measured {meaning}",
                           causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                           setter=self._input_setter(name))
        for name, (unit, meaning) in OUTPUTS.items():
            self._register(name, 0.0, unit, meaning, causality=Fmi2Causality.output,
                           variability=Fmi2Variability.continuous,
                           initial=Fmi2Initial.calculated, getter=self._output_getter(name))
        self._controller = None
        self._pending = None      # ControlOutput at the current inputs, not yet committed
        self._time = 0.0
        self._refusal = "not initialized"

    def _register(self, name, value, unit, description, **kwargs):
        register_real(self, name, value, unit, description, **kwargs)

    def _input_setter(self, name):
        def setter(value):
            setattr(self, name, value)
            self._pending = None
        return setter

    def _output_getter(self, name):
        def getter():
            out = self._evaluate()
            return math.nan if out is None else getattr(out, name)
        return getter

    # -- FMI calls ----------------------------------------------------------

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = float(start_time)

    def exit_initialization_mode(self):
        self._refusal = self._build_controller()
        if self._refusal:
            self.log(self._refusal, Fmi2Status.error)
        self._pending = None

    def _build_controller(self) -> str:
        """Make the controller from the parameters; return why not ("" on success)."""
        try:
            model = PendulumParameters().with_values(
                c1=0.0, c2=0.0, **{n: getattr(self, f"{n}_hat") for n in MODEL_PARAMETERS})
            gains = ControllerGains(**{n: getattr(self, n) for n in gain_names()})
            self._controller = SlidingModeController(
                model, gains, Variant.from_code(self.variant), dt=self.sample_period,
                theta1_ref=self.theta1_ref)
        except (ControllerError, ParameterError) as exc:
            self._controller = None
            return f"initialization refused: {exc}"
        return ""

    def do_step(self, current_time, step_size):
        problem = self._refusal or self._check_step(current_time, step_size)
        if not problem:
            out = self._evaluate()
            if out is None:
                problem = "no control output at the current inputs (see the previous message)"
        if problem:
            self.log(f"doStep refused: {problem}", Fmi2Status.error)
            return False
        self._controller.commit(out)
        # The outputs keep the values of t_k until an input is set again.
        self._pending = out._replace(weights=self._controller.weights)
        self._time = current_time + step_size
        return True

    def _check_step(self, current_time, step_size) -> str:
        period = self.sample_period
        if not abs(step_size - period) <= _STEP_RELATIVE_TOLERANCE * period:
            return (f"communication step {step_size!r} s is not the controller's sampling "
                    f"period sample_period = {period!r} s")
        return time_problem(current_time, self._time)

    # -- helpers ------------------------------------------------------------

    def _evaluate(self):
        """ControlOutput at the current inputs (computed once per input change)."""
        if self._pending is not None:
            return self._pending
        if self._controller is None:
            return None
        x = (self.theta1, self.theta2, self.omega1, self.omega2)
        if not all(math.isfinite(v) for v in x):
            self.log(f"measured state {x} is not finite", Fmi2Status.error)
            return None
        try:
            self._pending = self._controller.compute(x)
        except SingularControlError as exc:
            self.log(str(exc), Fmi2Status.error)
            return None
        return self._pending

    # -- FMU state: registered variables, weights, time ----------------------

    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        pending = self._pending
        state.update(
            _time=self._time, _refusal=self._refusal,
            _weights=list(self._controller.weights) if self._controller else None,
            _pending=None if pending is None else [*pending[:4], list(pending.weights)])
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        weights = state.pop("_weights", None)
        pending = state.pop("_pending", None)
        super()._set_fmu_state(state)  # the variables, _time and _refusal
        refusal = self._refusal
        if self._build_controller() and not refusal:
            self._refusal = "restored state has invalid parameters"
            self.log(self._refusal, Fmi2Status.error)
        if self._controller is not None and weights is not None:
            self._controller.weights = tuple(weights)
        self._pending = None if pending is None else ControlOutput(
            *pending[:4], weights=tuple(pending[4]))
