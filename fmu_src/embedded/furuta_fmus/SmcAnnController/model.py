"""What the controller FMU's calls do: a sampled-data sliding mode controller.

:class:`ControllerModel` is the model half of ``smc_ann_controller_slave``: a
thin wrapper of :class:`controllers.SlidingModeController`, the same code the
Python master runs, whose internal model is :mod:`furuta_model` called with
the ``*_hat`` parameters.

Sampled-data semantics
----------------------
* The outputs at t_k (``tau`` and the logged columns ``s``, ``d_hat``,
  ``kappa``) are a function of the inputs set at t_k and of the controller's
  state (the RBF weights): direct feedthrough, declared in the table.  They
  are computed when first read after an input changed.
* ``doStep(t_k, h)`` commits the state update computed at t_k (the adapted
  weights); the outputs then stay those of t_k until an input is set again.
* The sampling period is the communication step: ``sample_period``; doStep
  refuses any other step size, with a message.
"""

from __future__ import annotations

import math

from furuta_fmi.lifecycle import time_problem
from furuta_model import ParameterError, PendulumState, controller_model, same_step

from controllers import (
    ControlDivergence,
    ControllerError,
    ControllerGains,
    ControlOutput,
    SlidingModeController,
    Variant,
    gain_names,
    law,
)

from .variables import MODEL_PARAMETERS, TABLE

#: doStep's refusal of another step than the sampling period.
STEP_MESSAGE = (
    "communication step {step!r} s is not the controller's sampling period "
    "sample_period = {period!r} s"
)
#: doStep's refusal where there is no torque (after the getter's warning says why).
NO_OUTPUT_MESSAGE = "no control output at the current inputs (see the previous message)"
#: The parameter every communication step must equal (the controller's dt).
PERIOD_PARAMETER = "sample_period"
#: The parameters besides the model's and the gains, in the order :meth:`build_model`
#: checks them (after the model, then the gains); the native edition checks in this order.
SETTINGS_CHECKED = ("variant", PERIOD_PARAMETER, "theta1_ref")
_OUTPUTS = frozenset(TABLE.outputs)
_INPUTS = frozenset(TABLE.inputs)


class ControllerModel:
    """The controller's hooks for the adapters of :mod:`furuta_fmi` (see :mod:`furuta_fmi.fmi2`).

    ``log_warning(message)`` is the adapter's: a message at status warning.
    """

    TABLE = TABLE
    description = TABLE.description

    _controller = None
    _pending = None  # ControlOutput at the current inputs, not yet committed

    def variable_getter(self, name: str):
        if name not in _OUTPUTS:
            return None

        def getter():
            out = self._evaluate()
            return math.nan if out is None else getattr(out, name)

        return getter

    def variable_setter(self, name: str):
        if name not in _INPUTS:
            return None

        def setter(value):
            setattr(self, name, value)
            self._pending = None

        return setter

    def build_model(self) -> str:
        """Make the controller from the parameters; return why not ("" on success)."""
        try:
            model = controller_model(**{n: getattr(self, v) for n, v in MODEL_PARAMETERS.items()})
            gains = ControllerGains(**{n: getattr(self, n) for n in gain_names()})
            self._controller = SlidingModeController(
                model,
                gains,
                Variant.from_code(self.variant),
                dt=self.sample_period,
                theta1_ref=self.theta1_ref,
            )
        except (ControllerError, ParameterError) as exc:
            self._controller = None
            return str(exc)
        return ""

    def start_model(self) -> None:
        self._pending = None

    def step_problem(self, current_time, step_size) -> str:
        period = getattr(self, PERIOD_PARAMETER)
        # masters that keep time in integer nanoseconds hand over steps a few ulp off
        if not same_step(step_size, period):
            return STEP_MESSAGE.format(step=step_size, period=period)
        problem = time_problem(current_time, self.own_time)
        if problem:
            return problem
        if self._evaluate() is None:
            return NO_OUTPUT_MESSAGE
        return ""

    def advance_model(self, current_time, step_size) -> str:
        out = self._evaluate()
        self._controller.commit(out)
        # The outputs keep the values of t_k until an input is set again.
        self._pending = out._replace(weights=self._controller.weights)
        return ""

    def _evaluate(self):
        """ControlOutput at the current inputs (computed once per input change)."""
        if self._pending is not None:
            return self._pending
        if self._controller is None:
            return None
        x = (self.theta1, self.theta2, self.omega1, self.omega2)
        # No torque for this state (not finite, M_s = 0, or so large that the law's
        # outputs overflow): the outputs are NaN, the master's rule ends the run
        # there (a divergence).  A warning, not an error: the call is answered, not
        # refused (the FMU's loader returns fmi2Error for a message at status error).
        if not all(math.isfinite(v) for v in x):
            self.log_warning(law.PROBLEMS[law.NOT_FINITE].format(x=x))
            return None
        try:
            self._pending = self._controller.compute(x)
        except ControlDivergence as exc:  # SingularControlError or an output not finite
            self.log_warning(str(exc))
            return None
        return self._pending

    # -- FMU state: the weights and the pending output -------------------------

    def model_state(self) -> dict:
        pending = self._pending
        return {
            "weights": list(self._controller.weights) if self._controller else None,
            "pending": None if pending is None else [*pending[:4], list(pending.weights)],
        }

    def restore_model_state(self, state: dict) -> None:
        weights, pending = state.get("weights"), state.get("pending")
        if self.lifecycle.before_initialization:
            self._controller = None  # built at exitInitializationMode, not before
        if self._controller is not None and weights is not None:
            self._controller.weights = tuple(weights)
        self._pending = (
            None if pending is None else ControlOutput(*pending[:4], weights=tuple(pending[4]))
        )


assert set(PendulumState._fields) == _INPUTS

__all__ = ["ControllerModel"]
