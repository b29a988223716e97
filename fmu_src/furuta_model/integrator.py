"""Fixed-step classic Runge-Kutta integration of the pendulum.

The paper integrates the plant at 200 Hz (Sec. "Applied Example"): a
communication step H is split into n = ceil(H / max_substep) equal substeps,
so the last substep lands exactly on t + H and the torque is held over the
whole communication step (zero-order hold).
"""

from __future__ import annotations

import math

from .dynamics import dynamics
from .parameters import PendulumParameters

#: Internal step of the plant [s]: 200 Hz, paper Sec. "Applied Example".
MAX_SUBSTEP = 0.005

# A step of 0.035 s is 7.000000000000001 substeps of 0.005 s in binary floating
# point; ceil() of that must still be 7, so ratios within this relative slack
# of an integer are rounded to it.
_SUBSTEP_SLACK = 1e-9


def substep_count(step: float, max_substep: float = MAX_SUBSTEP) -> int:
    """Number n of equal substeps of at most ``max_substep`` in ``step`` [s]."""
    if not (step > 0.0 and math.isfinite(step)):
        raise ValueError(f"step size must be finite and > 0, got {step!r}")
    ratio = step / max_substep
    return max(1, math.ceil(ratio - _SUBSTEP_SLACK * max(1.0, ratio)))


def rk4_step(deriv, x, h: float):
    """One classic 4th-order Runge-Kutta step of dx/dt = deriv(x), autonomous."""
    k1 = deriv(x)
    k2 = deriv([xi + 0.5 * h * ki for xi, ki in zip(x, k1)])
    k3 = deriv([xi + 0.5 * h * ki for xi, ki in zip(x, k2)])
    k4 = deriv([xi + h * ki for xi, ki in zip(x, k3)])
    return tuple(xi + h / 6.0 * (a + 2.0 * b + 2.0 * c + d)
                 for xi, a, b, c, d in zip(x, k1, k2, k3, k4))


def advance(x, tau: float, p: PendulumParameters, step: float,
            max_substep: float = MAX_SUBSTEP):
    """State after one communication step ``step`` [s] with ``tau`` [N.m] held.

    Returns
    -------
    tuple of 4 floats
        The state at t + step.
    """
    n = substep_count(step, max_substep)
    h = step / n

    def deriv(y):
        return dynamics(y, tau, p)

    for _ in range(n):
        x = rk4_step(deriv, x, h)
    return x
