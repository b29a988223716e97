"""Equations of motion of the damped Furuta pendulum: the one source of truth.

With S = sin(theta2), C = cos(theta2), the damping coefficients c1, c2 and
the state of :class:`furuta_model.parameters.PendulumState`::

    (I1 + m2 l1^2 + m2 l2^2 S^2) th1'' + m2 l1 l2 C th2''
        + 2 m2 l2^2 S C th1' th2' - m2 l1 l2 S th2'^2 + c1 th1' = tau
    m2 l1 l2 C th1'' + (I2 + m2 l2^2) th2''
        - m2 l2^2 S C th1'^2 - m2 g l2 S + c2 th2' = 0

written as M(theta2) q'' = f(x) + [tau, 0]^T, Eq. (2) of the paper, with the
generalized force f = g - k - c q' (gravity, minus centrifugal/Coriolis
terms, minus viscous damping).

Relation to the paper's Eq. (11), derived from the Lagrangian
T = 1/2 (I1 + m2 l1^2 + m2 l2^2 S^2) th1'^2 + m2 l1 l2 C th1' th2'
+ 1/2 (I2 + m2 l2^2) th2'^2, V = m2 g l2 C (tests/models/test_dynamics.py checks
this symbolically):

* Eq. (11) as printed has a negative-definite mass matrix.  Together with its
  right-hand side it describes a *hanging* pendulum (this model with theta2
  measured from hanging and tau reversed).  The paper's own closed forms of
  M_s and f_s are those of the positive-definite upright model, so the printed
  left-hand side (M and k together) carries a sign error; the model here is
  the physically consistent one.
* The paper's coupling term is -m2 l1 l2 cos(theta2): its positive theta1 is
  this model's -theta1 (and its tau is -tau).  Equivalently, the paper's
  equations are these ones with l1 -> -l1.  This convention is used because in
  it the published gains stabilise the upright position; in the paper's they
  are unstable from any initial angle.
* The viscous damping c1 th1', c2 th2' is the one added in the Applied Example.

Beyond the paper: torque limit and Coulomb friction
---------------------------------------------------
Two effects of a real rig that the paper's plant leaves out; both are off at
the defaults of :class:`~furuta_model.parameters.PendulumParameters`, where
every operation and every double is the paper model's.

* The actuator saturates: the torque that acts is
  ``applied_torque(tau) = min(max(tau, -tau_max), tau_max)`` (identity for
  ``tau_max = inf``).  :func:`dynamics` applies it to the commanded torque,
  so a controller's model that carries the same tau_max predicts the same
  saturated motion.
* Each joint has Coulomb (dry) friction of level fc1, fc2 [N.m], smoothed
  with the rate scale omega_c [rad/s] so that the equations stay smooth for
  the fixed-step RK4::

      f1 -= fc1 tanh(th1' / omega_c),   f2 -= fc2 tanh(th2' / omega_c)

  i.e. the Euler-Lagrange equations with the generalized forces
  Q = (tau_a - c1 th1' - fc1 tanh(th1'/omega_c), -c2 th2' - fc2 tanh(th2'/omega_c)),
  tau_a the applied torque (tests/golden/generate_golden.py derives them so).

  What the smoothing does to stiction: with omega_c > 0 there is no true
  stiction.  Below |omega| ~ omega_c, tanh(omega/omega_c) ~ omega/omega_c, so
  the friction acts as a viscous damper of coefficient fc/omega_c
  [N.m.s/rad]; a joint under a constant torque tau smaller than fc does not
  stick but creeps at the rate where friction balances it,
  omega = omega_c atanh(tau/fc) (about tau omega_c / fc for tau << fc).
  Above a few omega_c the friction is the constant fc sign(omega) of the dry
  model.  A smaller omega_c is closer to true sticking but stiffer: its
  equivalent damper fc/omega_c must stay within the stability region of RK4
  at the 5 ms substep (h |lambda| < 2.78 with lambda ~ fc/omega_c over the
  joint's effective inertia; for the base at the paper's parameters,
  (M^-1)_11 <= 358 1/(kg.m2), so fc1/omega_c < 1.5 N.m.s/rad).

Only ``math`` and plain floats are used: the FMU needs nothing but the
standard library in its host's Python, and scalar math is several times faster
than numpy on a 4-element state.
"""

from __future__ import annotations

from math import cos, sin, tanh

from .parameters import PendulumParameters


def equations_of_motion(
    theta2: float, w1: float, w2: float, p: PendulumParameters
) -> tuple[float, float, float, float, float]:
    """Mass matrix and generalized forces of Eq. (2) at one state: *the* equations.

    Parameters
    ----------
    theta2 : float
        Pendulum angle from upright [rad].
    w1, w2 : float
        Base and pendulum rates omega1, omega2 [rad/s].
    p : PendulumParameters
        Plant (or model) parameters.

    Returns
    -------
    tuple of float
        (M11, M12, M22) [kg.m2] of the symmetric, positive-definite mass matrix,
        then (f1, f2) [N.m], the generalized forces f = g - k - c q' on the base
        and pendulum joints, minus the smoothed Coulomb friction
        fc tanh(omega / omega_c) of each joint (without the actuator torque).
    """
    s2 = sin(theta2)
    c2 = cos(theta2)
    m2l2 = p.m2 * p.l2
    f1 = -2.0 * m2l2 * p.l2 * s2 * c2 * w1 * w2 + m2l2 * p.l1 * s2 * w2 * w2 - p.c1 * w1
    f2 = m2l2 * p.l2 * s2 * c2 * w1 * w1 + m2l2 * p.g * s2 - p.c2 * w2
    # Without friction (the default) not one operation is added: f - 0.0 * tanh(...)
    # would turn a force of -0.0 into +0.0 and change the paper model's doubles.
    if p.fc1:
        f1 = f1 - p.fc1 * tanh(w1 / p.omega_c)
    if p.fc2:
        f2 = f2 - p.fc2 * tanh(w2 / p.omega_c)
    return (
        p.I1 + p.m2 * p.l1 * p.l1 + m2l2 * p.l2 * s2 * s2,
        m2l2 * p.l1 * c2,
        p.I2 + m2l2 * p.l2,
        f1,
        f2,
    )


def mass_matrix(theta2: float, p: PendulumParameters) -> tuple[float, float, float]:
    """Entries (M11, M12, M22) [kg.m2] of the mass matrix at ``theta2`` [rad]."""
    return equations_of_motion(theta2, 0.0, 0.0, p)[:3]


def generalized_forces(x, p: PendulumParameters) -> tuple[float, float]:
    """Generalized forces (f1, f2) [N.m] of Eq. (2) at the state ``x``, without tau."""
    return equations_of_motion(x[1], x[2], x[3], p)[3:]


def solve_mass(m: tuple[float, float, float], b1: float, b2: float) -> tuple[float, float]:
    """Solve M a = b for the symmetric 2x2 mass matrix M = ((M11, M12), (M12, M22))."""
    m11, m12, m22 = m
    det = m11 * m22 - m12 * m12
    return (m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det


def applied_torque(tau: float, p: PendulumParameters) -> float:
    """The torque [N.m] that acts on the base for a commanded ``tau`` [N.m].

    ``tau`` clipped to [-tau_max, tau_max]; for ``tau_max = inf`` (the
    default) it is ``tau`` itself, the same double (-0.0 and NaN included:
    comparisons, not min/max, which would turn NaN into a bound).
    """
    if tau > p.tau_max:
        return p.tau_max
    if tau < -p.tau_max:
        return -p.tau_max
    return tau


def dynamics(x, tau: float, p: PendulumParameters) -> tuple[float, float, float, float]:
    """Time derivative dx/dt of the state for a commanded base torque ``tau`` [N.m].

    Solves M q'' = f + [tau_a, 0]^T of Eq. (2) for q'', with tau_a the
    :func:`applied_torque` (the plant's hot path: one evaluation of the
    equations, the 2x2 solve written out).
    """
    m11, m12, m22, f1, f2 = equations_of_motion(x[1], x[2], x[3], p)
    b1 = f1 + applied_torque(tau, p)
    det = m11 * m22 - m12 * m12
    return (x[2], x[3], (m22 * b1 - m12 * f2) / det, (m11 * f2 - m12 * b1) / det)


def accelerations(x, tau: float, p: PendulumParameters) -> tuple[float, float]:
    """Angular accelerations (th1'' [rad/s2], th2'' [rad/s2]) for torque ``tau`` [N.m].

    ``tau`` is the commanded torque: it is clipped to +-tau_max as in :func:`dynamics`.
    """
    return dynamics(x, tau, p)[2:]


def energy(x, p: PendulumParameters) -> float:
    """Total mechanical energy T + V [J], with V = 0 at the pivot height.

    Conserved when c1 = c2 = fc1 = fc2 = 0 and tau = 0; the tests use it as an
    oracle.  Its rate along the motion is the power
    tau_a w1 - c1 w1^2 - c2 w2^2 - fc1 w1 tanh(w1/omega_c) - fc2 w2 tanh(w2/omega_c).
    """
    _, theta2, w1, w2 = x
    m11, m12, m22 = mass_matrix(theta2, p)
    kinetic = 0.5 * m11 * w1 * w1 + m12 * w1 * w2 + 0.5 * m22 * w2 * w2
    return kinetic + p.m2 * p.g * p.l2 * cos(theta2)
