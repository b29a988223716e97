"""LQR baseline: discrete-time linear-quadratic state feedback about upright.

u_k = -K (x_k - x_ref), x = (theta1, theta2, omega1, omega2),
x_ref = (theta1_ref, 0, 0, 0).  K minimises
sum_k (x_k - x_ref)^T Q (x_k - x_ref) + R u_k^2 for the linear model

* linearised at upright (x = 0, tau = 0) from the controller's model, i.e.
  :func:`furuta_model.dynamics` with the *estimated* parameters and no
  damping, as the SMC variants see the plant (central differences: the
  equations exist once), without its torque limit: the linear model is that
  of small torques, and a unit torque difference through a limit below
  1 N.m would measure the limit instead of the input gain B;
* discretised with a zero-order hold at the communication step h (the torque
  is held over each step): A_d = e^(A h), B_d = int_0^h e^(A s) ds B, from the
  exponential of the augmented matrix [[A, B], [0, 0]] h;
* K = (R + B_d^T P B_d)^-1 B_d^T P A_d with P from
  ``scipy.linalg.solve_discrete_are``.

The design needs numpy and scipy, which :mod:`controllers` (packaged into the
controller FMU, standard library only) may not import at its top: they are
imported inside the design functions (:func:`discretise_zoh`,
:func:`design_gain`), so importing this module (the FMU build, ``python -m
cosim run`` of another controller) does not load them.  The control law
itself is plain Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

from furuta_model import PendulumParameters, dynamics

from .protocol import Control

#: The LQR's name (``--controller lqr``, a swing-up's ``catch``).
LQR = "lqr"

#: Relative step of the central differences of the linearisation [1]: its
#: truncation error ~1e-12 and its rounding ~1e-10 relative.
_DIFF_STEP = 1e-6


def _weight(default: float, unit: str, description: str) -> float:
    return field(default=default, metadata={"unit": unit, "description": description})


@dataclass(frozen=True)
class LqrWeights:
    """Weights of the LQR cost: Q = diag(q_theta1, q_theta2, q_omega1, q_omega2), R = r.

    Raises
    ------
    ValueError
        If a weight is not finite, a q is negative or r is not positive.
    """

    q_theta1: float = _weight(1.0, "1/rad2", "weight of the base angle error in Q")
    q_theta2: float = _weight(10.0, "1/rad2", "weight of the pendulum angle in Q")
    q_omega1: float = _weight(0.1, "s2/rad2", "weight of the base rate in Q")
    q_omega2: float = _weight(0.1, "s2/rad2", "weight of the pendulum rate in Q")
    r: float = _weight(1.0, "1/(N2.m2)", "weight R of the torque")

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
            ):
                raise ValueError(f"{f.name} must be a finite number, got {value!r}")
            if f.name == "r" and value <= 0.0:
                raise ValueError(f"r must be > 0, got {value!r}")
            if f.name != "r" and value < 0.0:
                raise ValueError(f"{f.name} must be >= 0, got {value!r}")

    @property
    def q_diagonal(self) -> tuple[float, float, float, float]:
        return (self.q_theta1, self.q_theta2, self.q_omega1, self.q_omega2)


def linearise_upright(model: PendulumParameters) -> tuple[list, list]:
    """(A, B) of dx/dt = A x + B tau at upright, from :func:`furuta_model.dynamics`.

    Returns
    -------
    A : list of 4 lists of 4 float
        [1/s, 1/s2] by entry.
    B : list of 4 float
        [rad/(N.m.s2)] in the rate rows, 0 in the angle rows.
    """
    # The linearisation is that of the unsaturated plant (see the module docstring).
    model = replace(model, tau_max=math.inf)
    zero = (0.0, 0.0, 0.0, 0.0)
    columns = []
    for j in range(4):
        e = [0.0] * 4
        e[j] = _DIFF_STEP
        plus = dynamics(tuple(e), 0.0, model)
        minus = dynamics(tuple(-v for v in e), 0.0, model)
        columns.append([(a - b) / (2.0 * _DIFF_STEP) for a, b in zip(plus, minus)])
    a = [[columns[j][i] for j in range(4)] for i in range(4)]
    # The dynamics are affine in tau: one difference is exact up to rounding.
    plus, base = dynamics(zero, 1.0, model), dynamics(zero, 0.0, model)
    b = [p - q for p, q in zip(plus, base)]
    return a, b


def discretise_zoh(a, b, h: float):
    """(A_d, B_d) of the zero-order hold over ``h`` [s]: exp([[A, B], [0, 0]] h)."""
    import numpy as np
    from scipy.linalg import expm

    n = len(a)
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n] = a
    augmented[:n, n] = b
    phi = expm(augmented * h)
    return phi[:n, :n], phi[:n, n:]


def design_gain(
    model: PendulumParameters, h: float, weights: LqrWeights = LqrWeights()
) -> tuple[float, float, float, float]:
    """The LQR gain K [N.m/rad, N.m/rad, N.m.s/rad, N.m.s/rad] for ``model`` at step ``h`` [s].

    Raises
    ------
    ValueError
        If the Riccati equation has no stabilising solution for these weights.
    """
    import numpy as np
    from scipy.linalg import solve_discrete_are

    a_d, b_d = discretise_zoh(*linearise_upright(model), h)
    q = np.diag(weights.q_diagonal)
    r = np.array([[weights.r]])
    try:
        p = solve_discrete_are(a_d, b_d, q, r)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"no stabilising LQR solution for {weights}: {exc}") from None
    k = np.linalg.solve(r + b_d.T @ p @ b_d, b_d.T @ p @ a_d)
    return tuple(float(v) for v in k[0])


class LqrController:
    """u = -K (x - x_ref): the LQR baseline (``--controller lqr``), a protocol controller.

    Parameters
    ----------
    gain : sequence of 4 float
        K [N.m/rad, N.m/rad, N.m.s/rad, N.m.s/rad].
    theta1_ref : float
        Base set-point [rad].
    """

    Parameters = LqrWeights

    def __init__(self, gain, theta1_ref: float = 0.0):
        self.gain = tuple(float(v) for v in gain)
        self.theta1_ref = float(theta1_ref)

    @classmethod
    def from_scenario(cls, scenario, params: LqrWeights | None = None) -> LqrController:
        """K designed on the scenario's controller model at its communication step."""
        gain = design_gain(
            scenario.controller_model(), scenario.step, LqrWeights() if params is None else params
        )
        return cls(gain, scenario.theta1_ref)

    def step(self, y) -> Control:
        """The torque [N.m] at the measured outputs ``y``; s, d_hat, kappa are not logged."""
        k1, k2, k3, k4 = self.gain
        return Control(-(k1 * (y[0] - self.theta1_ref) + k2 * y[1] + k3 * y[2] + k4 * y[3]))
