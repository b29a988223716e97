"""Sliding mode controllers of the Furuta pendulum, with and without RBF compensator.

Sliding surface, Eq. (3), with tracking errors e1 = theta1 - theta1_ref and
e2 = theta2 (constant references)::

    s = alpha_a e1' + lambda_a e1 + alpha_u e2' + lambda_u e2
    sdot_r = lambda_a e1' + lambda_u e2'

Along the plant, s' = M_s u + f_s + d + sdot_r with
M_s = [alpha_a, alpha_u] M^-1 [1, 0]^T and f_s = [alpha_a, alpha_u] M^-1 f,
M and f being the mass matrix and generalized forces of Eq. (2); d collects
what the controller's model gets wrong.  The control law, Eq. (8), is::

    u = -(f_s + d_hat + sdot_r + kappa sw(s)) / M_s

(the paper's Eq. (12) prints ``-M_s [...]``; the inverse of Eqs. (6) and (8)
is meant).  M_s and f_s are evaluated numerically from the controller's own
model, :func:`furuta_model.equations_of_motion` called with the *estimated*
parameters, so the equations exist once.

Variants
--------
smc-sgn   sw = sgn(s), d_hat = 0, Eq. (6)
smc-sat   sw = sat(s / phi), d_hat = 0, Eq. (7)
smc-ann   sw = sat(s / phi), d_hat from the RBF network, Eqs. (8)-(10)

kappa = zeta + delta + |d_hat| (the paper's bound kappa_i >= zeta + delta_i + |d_hat_i|).
"""

from __future__ import annotations

import math
from enum import Enum
from typing import NamedTuple

from furuta_model import PendulumParameters, accelerations, paper

from . import law, rbf
from .gains import ControllerError, ControllerGains, gain_info, gain_names
from .law import sat, sgn
from .protocol import Column, ControlDivergence

_isfinite = math.isfinite


class SingularControlError(ControlDivergence):
    """The input gain M_s of the sliding surface is zero: no torque moves s."""


class Variant(str, Enum):
    """Controller variants of the paper's comparison (Fig. 3)."""

    SMC_SGN = "smc-sgn"
    SMC_SAT = "smc-sat"
    SMC_ANN = "smc-ann"

    @property
    def code(self) -> int:
        """Integer code of the variant (the controller FMU's ``variant``): 0, 1, 2
        (:data:`controllers.law.SGN`, ``SAT``, ``ANN``).  A dictionary look-up: the
        controller reads it at every step."""
        return _CODES[self]

    @classmethod
    def from_code(cls, code: int) -> Variant:
        """The variant of an integer code; ControllerError for an unknown one."""
        variants = list(cls)
        if isinstance(code, bool) or not isinstance(code, int) or not 0 <= code < len(variants):
            raise ControllerError(
                "variant must be "
                + ", ".join(f"{i} ({v.value})" for i, v in enumerate(variants))
                + f", got {code!r}"
            )
        return variants[code]


class ControlOutput(NamedTuple):
    """What the controller computes at one sampling instant."""

    tau: float  #: torque on the base [N.m]
    s: float  #: sliding variable [rad]
    d_hat: float  #: compensation term of Eq. (8) [rad/s]
    kappa: float  #: switching gain [rad/s]
    weights: tuple  #: RBF weights after this instant's adaptation


class SlidingModeController:
    """Sampled-data sliding mode controller (Eq. 8) of the Furuta pendulum.

    Parameters
    ----------
    model : PendulumParameters
        The controller's model of the plant (estimated parameters, usually
        :meth:`PendulumParameters.model_estimate`).
    gains : ControllerGains
    variant : Variant or str
        ``"smc-sgn"``, ``"smc-sat"`` or ``"smc-ann"``.
    dt : float
        Sampling period [s] (default the paper's step); the RBF adaptation is integrated with it.
    theta1_ref : float
        Constant base set-point [rad].

    It follows the controller protocol (:mod:`controllers.protocol`): its
    parameters are the gains, built by :meth:`from_scenario`; it logs s,
    d_hat and kappa (:attr:`columns`, the fields of :class:`ControlOutput`
    after ``tau``).
    """

    Parameters = ControllerGains
    columns = (
        Column("s", "rad", "sliding variable s, Eq. (3)"),
        Column("d_hat", "rad/s", "RBF compensation term d_hat, Eq. (9)"),
        Column("kappa", "rad/s", "switching gain kappa = zeta + delta + |d_hat|"),
    )

    def __init__(
        self,
        model: PendulumParameters,
        gains: ControllerGains = ControllerGains(),
        variant: Variant | str = Variant.SMC_ANN,
        dt: float = paper.STEP,
        theta1_ref: float = 0.0,
    ):
        try:
            self.variant = Variant(variant)
        except ValueError:
            raise ControllerError(
                f"unknown controller {variant!r}; known: {', '.join(v.value for v in Variant)}"
            ) from None
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ControllerError(f"sampling period dt must be finite and > 0, got {dt!r}")
        if not math.isfinite(theta1_ref):
            raise ControllerError(f"theta1_ref must be finite, got {theta1_ref!r}")
        self.model = model
        self.gains = gains
        self.dt = float(dt)
        self.theta1_ref = float(theta1_ref)
        self.centres = rbf.rbf_centres(gains.phi)
        self.widths = rbf.rbf_widths(gains.psi)
        self.weights = (0.0,) * len(self.centres)

    @classmethod
    def from_scenario(cls, scenario, params: ControllerGains | None = None):
        """The controller of ``scenario`` (its variant, model, step and set-point).

        ``params`` replaces the scenario's parameter set (its gains) when given.
        """
        return cls(
            scenario.controller_model(),
            scenario.params if params is None else params,
            scenario.controller,
            dt=scenario.step,
            theta1_ref=scenario.theta1_ref,
        )

    def reset(self) -> None:
        """Set the RBF weights back to zero, as at the start of a run."""
        self.weights = (0.0,) * len(self.centres)

    def sliding_variable(self, x) -> tuple[float, float]:
        """(s [rad], sdot_r [rad/s]) of Eq. (3) at the measured state ``x``."""
        return law.sliding_variable(x, self.theta1_ref, self.gains)

    def sliding_model(self, x, params: PendulumParameters | None = None) -> tuple[float, float]:
        """(M_s [rad/(N.m.s)], f_s [rad/s]) at ``x`` from ``params`` (default: own model)."""
        return law.sliding_model(x, self.gains, self.model if params is None else params)

    def compute(self, x) -> ControlOutput:
        """Control output at the measured state ``x``, without changing the controller.

        The RBF weights are adapted with this instant's s first and then
        evaluated (update, then evaluate); :meth:`commit` keeps the new weights.
        The law is :func:`controllers.law.control`, which the native controller
        FMU runs too.

        Raises
        ------
        SingularControlError
            If M_s is zero or not finite at ``x``.
        ControlDivergence
            If an output is not finite at a finite ``x`` (values so large that
            the law's arithmetic overflows; :func:`controllers.law.finite_outputs`).
        """
        out = law.control(
            x, self.weights, self.variant.code, self.theta1_ref, self.dt, self.gains, self.model
        )
        m_s = out[_M_S]
        if law.singular(m_s):
            raise SingularControlError(law.PROBLEMS[law.SINGULAR].format(m_s=m_s, x=tuple(x)))
        # law.finite_outputs(out), in one call: x * 0.0 is 0.0 for a finite x, else NaN
        if not _isfinite(out[0] * 0.0 + out[1] * 0.0 + out[2] * 0.0 + out[3] * 0.0):
            raise ControlDivergence(
                law.PROBLEMS[law.OUTPUT_NOT_FINITE].format(
                    x=tuple(x), **dict(zip(law.OUTPUTS, out))
                )
            )
        # The tuple's own constructor: ControlOutput's __new__ is a Python frame more.
        return _new_tuple(ControlOutput, (out[0], out[1], out[2], out[3], out[_N_OUTPUTS:]))

    def commit(self, out: ControlOutput) -> None:
        """Keep the RBF weights of ``out`` (the sampling instant is over)."""
        self.weights = out.weights

    def step(self, x) -> ControlOutput:
        """:meth:`compute` then :meth:`commit`: one sampling instant."""
        out = self.compute(x)
        self.weights = out.weights  # commit(out), without its call
        return out

    def actual_disturbance(self, x, tau: float, plant: PendulumParameters) -> float:
        """The disturbance d of s that d_hat estimates [rad/s].

        d = s'_plant - (M_s u + f_s + sdot_r) evaluated at ``x`` with torque
        ``tau``: the rate of change of s that the true plant ``plant`` gives,
        minus the part that the controller's own model predicts.  It collects
        the unmodelled damping and the parameter errors.
        """
        g = self.gains
        a1, a2 = accelerations(x, tau, plant)
        m_s, f_s = self.sliding_model(x)
        return g.alpha_a * a1 + g.alpha_u * a2 - (m_s * tau + f_s)


#: The code of each variant (:attr:`Variant.code`): its place in the enumeration.
_CODES = {v: i for i, v in enumerate(Variant)}
assert [v.code for v in Variant] == [law.SGN, law.SAT, law.ANN]
#: Where M_s and the RBF weights are in :func:`controllers.law.control`'s result.
_M_S = law.OUTPUTS.index("m_s")
_N_OUTPUTS = len(law.OUTPUTS)
assert law.OUTPUTS[:4] == ControlOutput._fields[:4]
_new_tuple = tuple.__new__

__all__ = [
    "ControlOutput",
    "ControllerError",
    "ControllerGains",
    "SingularControlError",
    "SlidingModeController",
    "Variant",
    "gain_info",
    "gain_names",
    "sat",
    "sgn",
]
