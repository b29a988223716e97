"""What the plant FMU's calls do, whatever its FMI version: set-up, step, derivatives, refusals.

:class:`PlantModel` is the model half of each plant slave (FMI 2.0:
``furuta_pendulum_slave``, FMI 3.0: ``furuta_pendulum_fmi3_slave``); the
adapters of :mod:`furuta_fmi` call its hooks and hold its variables as
attributes named as in :data:`furuta_fmus.FurutaPendulum.TABLE`.  The physics
is :mod:`furuta_model`'s: this module only reads the variables, applies the
refusal rules below and calls the model.

Refusal rules (each a message, "" when the call can be taken):

* a parameter out of its range (a mass that is not > 0, ...) or an initial
  state that is not finite: initialization is refused
  (:class:`furuta_model.ParameterError`'s message);
* a communication step that is not finite and > 0, or needs more than
  :data:`MAX_SUBSTEPS_PER_STEP` internal steps;
* a ``currentCommunicationPoint`` that is not the FMU's time;
* an input ``tau`` that is not finite.

A step whose state would become non-finite is discarded, the state kept
(also when an RK4 stage reaches an infinite angle, where ``math.sin`` raises).
"""

from __future__ import annotations

import inspect
import math

import furuta_model
from furuta_fmi.lifecycle import Lifecycle, time_problem
from furuta_model import (
    MAX_SUBSTEP,
    ParameterError,
    PendulumParameters,
    PendulumState,
    advance,
    check_state,
    dynamics,
    parameter_names,
)

from .variables import TABLE

# One doStep integrates ceil(H / 5 ms) substeps; a step needing more than this
# (H > 5000 s) is refused, so that one call cannot run for hours (H = 1e300
# would never return).
MAX_SUBSTEPS_PER_STEP = 1_000_000

_INITIAL_VALUES = tuple(TABLE.initial_values[name] for name in PendulumState._fields)
_NAN = float("nan")
_isfinite = math.isfinite  # read once: advance_model runs at every step
# What Python's math raises on a non-finite or overflowing argument (sin(inf),
# cos(inf)) where IEEE arithmetic, and the native edition's C, give inf or NaN.
_NON_FINITE_ERRORS = (ValueError, ArithmeticError)


def step_problem(current_time: float, step_size: float, own_time: float, tau: float) -> str:
    """Why ``doStep(current_time, step_size)`` with input ``tau`` cannot be taken ("" if it can)."""
    if not (step_size > 0.0 and math.isfinite(step_size)):
        return f"communication step size must be finite and > 0, got {step_size!r}"
    if step_size > MAX_SUBSTEPS_PER_STEP * MAX_SUBSTEP:
        return (
            f"communication step size {step_size!r} s needs more than "
            f"{MAX_SUBSTEPS_PER_STEP} internal steps of {MAX_SUBSTEP} s"
        )
    problem = time_problem(current_time, own_time)
    if problem:
        return problem
    if not math.isfinite(tau):
        return f"input tau must be finite, got {tau!r}"
    return ""


def read_setup(values) -> tuple[PendulumParameters, PendulumState]:
    """Parameters and initial state from ``values(name)``, the slave's current values.

    Raises
    ------
    furuta_model.ParameterError
        Naming the first parameter or initial-state value out of range.
    """
    params = PendulumParameters(**{n: values(n) for n in parameter_names()})
    x0 = check_state(PendulumState(*(values(n) for n in _INITIAL_VALUES)))
    return params, x0


class PlantModel:
    """The plant's hooks for the adapters of :mod:`furuta_fmi` (see :mod:`furuta_fmi.fmi2`)."""

    TABLE = TABLE
    description = TABLE.description

    _params = PendulumParameters()
    _x0 = PendulumState()

    def variable_getter(self, name: str):
        function = TABLE.computed_outputs.get(name)
        if function is None:
            return None
        return lambda: self._computed_output(function)

    def _computed_output(self, function: str) -> float:
        """A computed output (``tau_applied``) with the parameters in force; before
        initialization ends, or after it was refused, with the values set so far
        (NaN while they are invalid)."""
        params = self._params
        if self.lifecycle in (Lifecycle.INSTANTIATED, Lifecycle.REFUSED):
            try:
                params, _ = read_setup(lambda name: getattr(self, name))
            except ParameterError:
                return _NAN
        fn = getattr(furuta_model, function)
        args = {"x": self.state(), "p": params}
        return fn(
            *(args[n] if n in args else getattr(self, n) for n in inspect.signature(fn).parameters)
        )

    def build_model(self) -> str:
        try:
            self._params, self._x0 = read_setup(lambda name: getattr(self, name))
        except ParameterError as exc:
            return str(exc)
        return ""

    def start_model(self) -> None:
        self.set_state(self._x0)

    def step_problem(self, current_time, step_size) -> str:
        return step_problem(current_time, step_size, self.own_time, self.tau)

    def advance_model(self, current_time, step_size) -> str:
        try:
            x = advance(
                (self.theta1, self.theta2, self.omega1, self.omega2),
                self.tau,
                self._params,
                step_size,
            )
        except _NON_FINITE_ERRORS:  # math.sin(inf) raises where C's sin gives NaN
            x = (_NAN, _NAN, _NAN, _NAN)
        x0, x1, x2, x3 = x
        if not (_isfinite(x0) and _isfinite(x1) and _isfinite(x2) and _isfinite(x3)):
            return (
                f"state became non-finite in the step from t = {current_time!r} s "
                f"(tau = {self.tau!r} N.m); step discarded, state kept"
            )
        self.theta1, self.theta2, self.omega1, self.omega2 = x0, x1, x2, x3
        return ""

    # -- Model Exchange ---------------------------------------------------------

    def state(self) -> tuple[float, float, float, float]:
        return (self.theta1, self.theta2, self.omega1, self.omega2)

    def set_state(self, x) -> None:
        self.theta1, self.theta2, self.omega1, self.omega2 = x

    def derivative_problem(self, before_initialization: bool) -> tuple[str, PendulumParameters]:
        """Why the derivatives cannot be computed now ("" if they can), and the parameters.

        In initialization mode the derivatives are initial unknowns of the
        parameters as they are then.
        """
        params = self._params
        if before_initialization:
            try:
                params, _ = read_setup(lambda name: getattr(self, name))
            except ParameterError as exc:
                return str(exc), params
        if not math.isfinite(self.tau):
            return f"input tau must be finite, got {self.tau!r}", params
        return "", params

    def derivatives(self, params: PendulumParameters) -> list:
        """dx/dt at the current state and input for ``params`` (NaN where the state
        is not finite, as in C)."""
        try:
            return list(dynamics(self.state(), self.tau, params))
        except _NON_FINITE_ERRORS:
            return [_NAN] * len(_INITIAL_VALUES)


__all__ = ["MAX_SUBSTEPS_PER_STEP", "PlantModel", "read_setup", "step_problem"]
