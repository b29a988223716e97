"""A controller of your own: linear state feedback with a torque limit.

Run it on the project's plant, in a comparison and in a sweep::

    python -m cosim run --controller examples/state_feedback.py:StateFeedback
    python -m cosim run --controller examples/state_feedback.py:StateFeedback \
        --controller-param help
    python -m cosim compare --controllers smc-ann,lqr,examples/state_feedback.py:StateFeedback
    python -m cosim sweep --controllers examples/state_feedback.py:StateFeedback \
        --grid k_theta2=-25:-10:4 --grid theta2_0=0.1,0.3 --workers 0

The protocol (``controllers/protocol.py``): a ``Parameters`` dataclass whose
fields carry default, unit and description; construction from the scenario
and the parameters; ``step(y)`` once per communication point with the
measured (theta1, theta2, omega1, omega2), returning the torque [N.m].
The default gains are the LQR baseline's for the demo scenario, rounded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


def _gain(default: float, unit: str, description: str) -> float:
    return field(default=default, metadata={"unit": unit, "description": description})


@dataclass(frozen=True)
class Gains:
    """u = -(k_theta1 (theta1 - ref) + k_theta2 theta2 + k_omega1 omega1 + k_omega2 omega2)."""

    k_theta1: float = _gain(-0.57, "N.m/rad", "feedback of the base angle error")
    k_theta2: float = _gain(-16.6, "N.m/rad", "feedback of the pendulum angle")
    k_omega1: float = _gain(-0.37, "N.m.s/rad", "feedback of the base rate")
    k_omega2: float = _gain(-2.57, "N.m.s/rad", "feedback of the pendulum rate")
    tau_max: float = _gain(math.inf, "N.m", "torque limit (inf: none)")

    def __post_init__(self) -> None:
        if not self.tau_max > 0.0:
            raise ValueError(f"tau_max must be > 0, got {self.tau_max!r}")


class StateFeedback:
    """Linear state feedback about upright, saturated at +-tau_max."""

    Parameters = Gains

    def __init__(self, scenario, params: Gains):
        self.k = (params.k_theta1, params.k_theta2, params.k_omega1, params.k_omega2)
        self.tau_max = params.tau_max
        self.theta1_ref = scenario.theta1_ref

    def step(self, y) -> float:
        k1, k2, k3, k4 = self.k
        tau = -(k1 * (y[0] - self.theta1_ref) + k2 * y[1] + k3 * y[2] + k4 * y[3])
        return max(-self.tau_max, min(self.tau_max, tau))
