"""The damped oscillator's physics: m x'' + c x' + k x = F, classic RK4 with fixed substeps.

Standard library only (embedded in its FMUs; the native edition translates this
module to C).

======  ======  ================================
state   unit    meaning
======  ======  ================================
``x``   m       position (0: spring at rest)
``v``   m/s     velocity dx/dt
======  ======  ================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import NamedTuple


class ParameterError(ValueError):
    """A parameter is outside its valid range."""


class Range(NamedTuple):
    """A valid range: ``value > minimum`` (or ``>=``), finite or not (read by the generator)."""

    minimum: float
    inclusive: bool
    allow_inf: bool
    text: str

    def admits(self, value: float) -> bool:
        if math.isnan(value) or (math.isinf(value) and not self.allow_inf):
            return False
        return value >= self.minimum if self.inclusive else value > self.minimum


RANGES = {
    "positive": Range(0.0, False, False, "> 0"),
    "nonnegative": Range(0.0, True, False, ">= 0"),
}

#: Internal step [s]: 1 ms, 1/500 of the undamped period at the default parameters.
MAX_SUBSTEP = 0.001
_SUBSTEP_SLACK = 1e-9


def _param(default, unit, symbol, description, valid="positive"):
    return field(
        default=default,
        metadata={"unit": unit, "symbol": symbol, "description": description, "range": valid},
    )


@dataclass(frozen=True)
class OscillatorParameters:
    """Mass, damping and stiffness; the defaults are underdamped (zeta = 0.1)."""

    m: float = _param(1.0, "kg", "m", "mass")
    c: float = _param(0.4, "N.s/m", "c", "damping coefficient", "nonnegative")
    k: float = _param(4.0, "N/m", "k", "spring stiffness")

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"parameter {f.name} must be a real number, got {value!r}")
            valid = RANGES[f.metadata["range"]]
            if not math.isfinite(value):
                raise ParameterError(f"parameter {f.name} must be finite, got {value!r}")
            if not valid.admits(value):
                raise ParameterError(
                    f"parameter {f.name} ({f.metadata['description']}) must be {valid.text} "
                    f"[{f.metadata['unit']}], got {value!r}"
                )


def dynamics(x, F: float, p: OscillatorParameters) -> tuple[float, float]:
    """dx/dt = v, dv/dt = (F - c v - k x) / m."""
    pos, vel = x
    return (vel, (F - p.c * vel - p.k * pos) / p.m)


def substep_count(step: float, max_substep: float = MAX_SUBSTEP) -> int:
    """Number of equal substeps of at most ``max_substep`` in ``step`` [s]."""
    if not (step > 0.0 and math.isfinite(step)):
        raise ValueError(f"step size must be finite and > 0, got {step!r}")
    ratio = step / max_substep
    return max(1, math.ceil(ratio - _SUBSTEP_SLACK * max(1.0, ratio)))


def rk4_step(x, h: float, F: float, p: OscillatorParameters):
    """One classic 4th-order Runge-Kutta step, two states."""
    x0, x1 = x
    hh = 0.5 * h
    a0, a1 = dynamics((x0, x1), F, p)
    b0, b1 = dynamics((x0 + hh * a0, x1 + hh * a1), F, p)
    c0, c1 = dynamics((x0 + hh * b0, x1 + hh * b1), F, p)
    d0, d1 = dynamics((x0 + h * c0, x1 + h * c1), F, p)
    h6 = h / 6.0
    return (x0 + h6 * (a0 + 2.0 * b0 + 2.0 * c0 + d0), x1 + h6 * (a1 + 2.0 * b1 + 2.0 * c1 + d1))


def advance(x, F: float, p: OscillatorParameters, step: float, max_substep: float = MAX_SUBSTEP):
    """The state after one communication step ``step`` [s] with ``F`` [N] held."""
    n = substep_count(step, max_substep)
    h = step / n
    for _ in range(n):
        x = rk4_step(x, h, F, p)
    return x
