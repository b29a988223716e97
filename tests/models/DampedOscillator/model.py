"""What the oscillator FMU's calls do, whatever its FMI version (the hooks of
:mod:`furuta_fmi.slave`).

Refusals: a parameter out of its range or an initial state that is not finite
refuses initialization; a step that is not finite and > 0, needs more than
:data:`MAX_SUBSTEPS_PER_STEP` substeps or starts off the FMU's time is refused;
an input that is not finite is refused.
"""

from __future__ import annotations

import math
from dataclasses import fields

from furuta_fmi.lifecycle import time_problem

from .physics import MAX_SUBSTEP, OscillatorParameters, ParameterError, advance, dynamics
from .variables import STATES, TABLE

MAX_SUBSTEPS_PER_STEP = 1_000_000
_NAMES = tuple(f.name for f in fields(OscillatorParameters))


def read_setup(values):
    """Parameters and initial state from ``values(name)`` (ParameterError: the first bad one)."""
    params = OscillatorParameters(**{n: values(n) for n in _NAMES})
    x0 = []
    for name in STATES:
        value = values(TABLE.initial_values[name])
        if not math.isfinite(value):
            raise ParameterError(f"initial state {name} must be a finite number, got {value!r}")
        x0.append(float(value))
    return params, tuple(x0)


class OscillatorModel:
    """The oscillator's hooks for the adapters of :mod:`furuta_fmi`."""

    TABLE = TABLE
    description = TABLE.description

    _params = OscillatorParameters()
    _x0 = (0.0, 0.0)

    def build_model(self) -> str:
        try:
            self._params, self._x0 = read_setup(lambda name: getattr(self, name))
        except ParameterError as exc:
            return str(exc)
        return ""

    def start_model(self) -> None:
        self.x, self.v = self._x0

    def step_problem(self, current_time, step_size) -> str:
        if not (step_size > 0.0 and math.isfinite(step_size)):
            return f"communication step size must be finite and > 0, got {step_size!r}"
        if step_size > MAX_SUBSTEPS_PER_STEP * MAX_SUBSTEP:
            return (
                f"communication step size {step_size!r} s needs more than "
                f"{MAX_SUBSTEPS_PER_STEP} internal steps of {MAX_SUBSTEP} s"
            )
        problem = time_problem(current_time, self.own_time)
        if problem:
            return problem
        if not math.isfinite(self.F):
            return f"input F must be finite, got {self.F!r}"
        return ""

    def advance_model(self, current_time, step_size) -> str:
        x = advance((self.x, self.v), self.F, self._params, step_size)
        if not all(math.isfinite(v) for v in x):
            return (
                f"state became non-finite in the step from t = {current_time!r} s; "
                f"step discarded, state kept"
            )
        self.x, self.v = x
        return ""

    def derivative_problem(self, before_initialization: bool):
        params = self._params
        if before_initialization:
            try:
                params, _ = read_setup(lambda name: getattr(self, name))
            except ParameterError as exc:
                return str(exc), params
        if not math.isfinite(self.F):
            return f"input F must be finite, got {self.F!r}", params
        return "", params

    def derivatives(self, params) -> list:
        return list(dynamics((self.x, self.v), self.F, params))


__all__ = ["MAX_SUBSTEPS_PER_STEP", "OscillatorModel", "read_setup"]
