"""The control law of the sliding mode controllers, Eqs. (3)-(10), as pure functions.

:class:`controllers.SlidingModeController` calls these functions, and so does
the native controller FMU: ``fmu_src/packaging/native/translate.py`` reads
this module (with :mod:`controllers.rbf` and :mod:`furuta_model.dynamics`)
and writes the same functions in C, operation for operation.  They are
therefore written in the translator's subset (floats, ints, tuples of a
known length, ``for ... in zip(...)``, the gains ``g`` and the controller's
model ``p`` read by attribute); see that module for what it accepts.

:func:`control` computes one sampling instant: its result is the tuple
:data:`OUTPUTS` (tau, s, d_hat, kappa, M_s) followed by the RBF weights
after the instant's adaptation.  Where M_s is zero or not finite
(:func:`singular`) there is no torque: tau, d_hat and kappa are NaN and the
weights are returned unchanged; the caller says why with :data:`PROBLEMS`.
Where a measured state is finite but so large that the law's arithmetic
overflows, the outputs are not finite (:func:`finite_outputs`): no control
output either.  :func:`problem` applies these rules in this order.
"""

from __future__ import annotations

from math import isfinite

from furuta_model import PendulumParameters, equations_of_motion, solve_mass

from .gains import ControllerGains
from .rbf import activations, adapt, evaluate, rbf_centres, rbf_widths

#: Variant codes (:attr:`controllers.Variant.code`): sgn(s); sat(s/phi); sat(s/phi) + RBF.
SGN, SAT, ANN = 0, 1, 2
#: Names of the first values of :func:`control`'s result (the RBF weights follow).
OUTPUTS = ("tau", "s", "d_hat", "kappa", "m_s")
#: Why there is no control output ({x}: the measured state, {m_s}, {tau}, ...: the
#: values of :data:`OUTPUTS`), by the code :func:`problem` returns.
NOT_FINITE, SINGULAR, OUTPUT_NOT_FINITE = 1, 2, 3
PROBLEMS = {
    NOT_FINITE: "measured state {x} is not finite",
    SINGULAR: "sliding-surface input gain M_s = {m_s!r} at state {x}",
    OUTPUT_NOT_FINITE: (
        "control law's output is not finite at the measured state {x}: "
        "tau = {tau!r}, s = {s!r}, d_hat = {d_hat!r}, "
        "kappa = {kappa!r}"
    ),
}


def sat(z: float) -> float:
    """Saturation function of Eq. (7)."""
    return max(-1.0, min(1.0, z))


def sgn(z: float) -> float:
    """Sign function with sgn(0) = 0."""
    return 1.0 if z > 0.0 else (-1.0 if z < 0.0 else 0.0)


def sliding_variable(x, theta1_ref: float, g: ControllerGains) -> tuple[float, float]:
    """(s [rad], sdot_r [rad/s]) of Eq. (3) at the measured state ``x``."""
    _, theta2, w1, w2 = x
    e1 = x[0] - theta1_ref
    s = g.alpha_a * w1 + g.lambda_a * e1 + g.alpha_u * w2 + g.lambda_u * theta2
    return (s, g.lambda_a * w1 + g.lambda_u * w2)


def sliding_model(x, g: ControllerGains, p: PendulumParameters) -> tuple[float, float]:
    """(M_s [rad/(N.m.s)], f_s [rad/s]) at ``x`` from the model ``p``, through
    :func:`furuta_model.equations_of_motion`."""
    m11, m12, m22, f1, f2 = equations_of_motion(x[1], x[2], x[3], p)
    m = (m11, m12, m22)
    b1, b2 = solve_mass(m, 1.0, 0.0)
    a1, a2 = solve_mass(m, f1, f2)
    return (g.alpha_a * b1 + g.alpha_u * b2, g.alpha_a * a1 + g.alpha_u * a2)


def singular(m_s: float) -> bool:
    """True where no torque moves s: M_s zero or not finite."""
    return m_s == 0.0 or not isfinite(m_s)


def finite_outputs(out) -> bool:
    """True where tau, s, d_hat and kappa of :func:`control`'s result ``out`` are finite.

    The new weights then are too: a weight that is not finite makes its term
    of d_hat, w * Psi with Psi >= 0, not finite (inf * 0.0 is NaN).
    """
    return isfinite(out[0]) and isfinite(out[1]) and isfinite(out[2]) and isfinite(out[3])


def problem(
    x,
    weights,
    variant: int,
    theta1_ref: float,
    dt: float,
    g: ControllerGains,
    p: PendulumParameters,
) -> int:
    """0 if there is a control output at ``x`` (the arguments of :func:`control`), else
    the code of :data:`PROBLEMS`."""
    if not (isfinite(x[0]) and isfinite(x[1]) and isfinite(x[2]) and isfinite(x[3])):
        return NOT_FINITE
    m_s, _ = sliding_model(x, g, p)
    if singular(m_s):
        return SINGULAR
    if not finite_outputs(control(x, weights, variant, theta1_ref, dt, g, p)):
        return OUTPUT_NOT_FINITE
    return 0


def control(
    x,
    weights,
    variant: int,
    theta1_ref: float,
    dt: float,
    g: ControllerGains,
    p: PendulumParameters,
):
    """(tau, s, d_hat, kappa, M_s, *weights) of Eq. (8) at the measured state ``x``.

    ``weights`` are the RBF weights before the instant; smc-ann adapts them
    with this instant's s first (Euler step ``dt`` of Eq. (10)) and then
    evaluates the network (update, then evaluate).
    """
    s, sdot_r = sliding_variable(x, theta1_ref, g)
    m_s, f_s = sliding_model(x, g, p)
    if singular(m_s):
        return (float("nan"), s, float("nan"), float("nan"), m_s) + weights
    new = weights
    d_hat = 0.0
    if variant == SGN:
        switching = sgn(s)
    else:
        switching = sat(s / g.phi)
        if variant == ANN:
            psi_s = activations(s, rbf_centres(g.phi), rbf_widths(g.psi))
            new = adapt(weights, s, psi_s, g.eta, dt)
            d_hat = evaluate(new, psi_s)
    kappa = g.zeta + g.delta + abs(d_hat)
    tau = -(f_s + d_hat + sdot_r + kappa * switching) / m_s
    return (tau, s, d_hat, kappa, m_s) + new


__all__ = [
    "ANN",
    "NOT_FINITE",
    "OUTPUTS",
    "OUTPUT_NOT_FINITE",
    "PROBLEMS",
    "SAT",
    "SGN",
    "SINGULAR",
    "control",
    "finite_outputs",
    "problem",
    "sat",
    "sgn",
    "singular",
    "sliding_model",
    "sliding_variable",
]
