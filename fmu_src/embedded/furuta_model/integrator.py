"""Fixed-step classic Runge-Kutta integration of the pendulum.

The paper integrates the plant at 200 Hz (Sec. "Applied Example"): a
communication step H is split into n = ceil(H / max_substep) equal substeps,
so the last substep lands exactly on t + H and the torque is held over the
whole communication step (zero-order hold).
"""

from __future__ import annotations

import math

from .dynamics import dynamics
from .grid import TIME_TOLERANCE
from .paper import PLANT_STEP
from .parameters import PendulumParameters

#: Internal step of the plant [s]: 200 Hz, paper Sec. "Applied Example".
MAX_SUBSTEP = PLANT_STEP

# A step of 0.035 s is 7.000000000000001 substeps of 0.005 s in binary floating
# point; ceil() of that must still be 7, so ratios within the grid's tolerance
# (furuta_model.grid) of an integer are rounded to it.


def substep_count(step: float, max_substep: float = MAX_SUBSTEP) -> int:
    """Number n of equal substeps of at most ``max_substep`` in ``step`` [s]."""
    if not (step > 0.0 and math.isfinite(step)):
        raise ValueError(f"step size must be finite and > 0, got {step!r}")
    ratio = step / max_substep
    return max(1, math.ceil(ratio - TIME_TOLERANCE * max(1.0, ratio)))


def rk4_step(deriv, x, h: float, *args):
    """One classic 4th-order Runge-Kutta step of dx/dt = deriv(x, *args), 4 states.

    Written out for four states: this is the plant's hot path, and the
    unrolled form costs about half of a generic loop over the components.
    """
    x0, x1, x2, x3 = x
    hh = 0.5 * h
    a0, a1, a2, a3 = deriv((x0, x1, x2, x3), *args)
    b0, b1, b2, b3 = deriv((x0 + hh * a0, x1 + hh * a1, x2 + hh * a2, x3 + hh * a3), *args)
    c0, c1, c2, c3 = deriv((x0 + hh * b0, x1 + hh * b1, x2 + hh * b2, x3 + hh * b3), *args)
    d0, d1, d2, d3 = deriv((x0 + h * c0, x1 + h * c1, x2 + h * c2, x3 + h * c3), *args)
    h6 = h / 6.0
    return (
        x0 + h6 * (a0 + 2.0 * b0 + 2.0 * c0 + d0),
        x1 + h6 * (a1 + 2.0 * b1 + 2.0 * c1 + d1),
        x2 + h6 * (a2 + 2.0 * b2 + 2.0 * c2 + d2),
        x3 + h6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3),
    )


def advance(x, tau: float, p: PendulumParameters, step: float, max_substep: float = MAX_SUBSTEP):
    """State after one communication step ``step`` [s] with ``tau`` [N.m] held.

    Returns
    -------
    tuple of 4 floats
        The state at t + step.
    """
    n = substep_count(step, max_substep)
    h = step / n
    for _ in range(n):
        x = rk4_step(dynamics, x, h, tau, p)
    return x
