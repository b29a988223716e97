"""Tests of the plant model package ``furuta_model`` against independent oracles.

Oracles (the expected values never come from the code under test, except in
the deliberate identity advance(0.01) == two rk4_step(0.005)):

* a symbolic Euler-Lagrange derivation with sympy from the Lagrangian
  L = T - V and the Rayleigh dissipation D (accelerations, mass matrix,
  generalized forces, energy; the mass matrix is also the Hessian of T in the
  rates);
* the paper's Eq. (11) typed in exactly as printed, and the closed-form
  linearisation rate about theta2 = 0 (the erratum documented in
  ``furuta_model.dynamics``);
* conservation of energy without damping and torque, and the exact power
  balance dE/dt = tau*omega1 - c1*omega1^2 - c2*omega2^2 with damping;
* ``scipy.integrate.solve_ivp`` (DOP853, rtol = atol = 1e-12) as a reference
  solution for the observed order of the fixed-step RK4 integrator, and the
  degree-4 Taylor polynomial that one RK4 step equals on a linear system;
* hand-computed substep counts and the validation rules stated in the
  docstrings of ``furuta_model.parameters``.
"""

from __future__ import annotations

import math
import re
from functools import cache
from types import SimpleNamespace

import furuta_model as fm
import numpy as np
import pytest
import sympy as sp
from furuta_model import ParameterError, PendulumParameters, check_state
from numpy.testing import assert_allclose, assert_array_equal
from scipy.integrate import solve_ivp

# --------------------------------------------------------------------------
# Seeds and tolerances
# --------------------------------------------------------------------------

#: Seed of the random states/torques/parameter sets of the symbolic oracle test.
SEED_SYMBOLIC = 20240611
#: Seed of the random states of the power-balance test.
SEED_POWER = 7
#: Number of random samples of the symbolic oracle test.
N_SYMBOLIC = 200
#: Number of random samples of the power-balance test.
N_POWER = 200

# Same formulas, another operation order, float64 (eps 2.2e-16): measured max
# relative deviation 4.1e-16 (M), 8.7e-15 (E, and f away from its zeros) -> 1e-13.
RTOL_SYMBOLIC = 1e-13
# Accelerations add a 2x2 solve with cond(M) <= 111 for the random parameter
# sets: measured max relative deviation 7.1e-15 away from zeros -> 1e-12.
RTOL_ACCEL = 1e-12
# Absolute floor, times the largest |value| of the batch, for entries that
# cancel to ~0 (f, a near theta2 = 0): measured max |diff| / max |value|
# 1.6e-16 (f), 2.8e-16 (E), 4.9e-15 (a) -> 1e-13.
ATOL_SYMBOLIC_SCALE = 1e-13

# Linearisation by central differences with step 1e-6 about an equilibrium
# (f(0) = 0, so rounding is ~eps |J|): truncation ~h^2 = 1e-12 relative;
# measured eigenvalue deviation 1.3e-12 (project), 1.1e-16 (printed, exact
# sympy Jacobian) -> 1e-10.
FD_STEP_LINEARISATION = 1e-6
RTOL_LINEARISATION = 1e-10
# Real parts (printed) / imaginary parts (project) that must vanish: the
# Jacobians have exact zeros and eig returns exact 0 (measured) -> 1e-9 s^-1.
ATOL_REAL_PART = 1e-9
# The paper's damping slows the upright fall a little: measured unstable
# eigenvalue 7.823 s^-1 vs 7.996 s^-1 undamped (-2.2 %) -> 5 %.
RTOL_DAMPED_RATE = 0.05

# Energy drift of RK4 with the 5 ms plant substep over 10 s, c = 0, tau = 0:
# measured max relative drift 1.9e-5, 3.27e-5, 2.5e-5, 3.3e-8 for the
# ENERGY_STATES -> 1e-4 (3x margin over the worst, (0, 1, 0, 0)).
ENERGY_DRIFT_RTOL = 1e-4
# Halving the RK4 substep must shrink the drift by >= 2^3.7 (4th order with a
# little pre-asymptotic slack); measured ratios 20.6, 25.9, 21.9, 17.9.
MIN_DRIFT_RATIO = 2.0**3.7

# Central differences of the energy with step 1e-5: exact up to rounding in the
# rates (E is quadratic in them), truncation ~h^2 = 1e-10 in theta2, rounding
# ~eps |E| / h; relative to the sum of the |terms| of the chain rule the
# measured worst residual is 6.9e-10 over the N_POWER samples -> 1e-8.
FD_STEP_POWER = 1e-5
RTOL_POWER = 1e-8

# Observed RK4 order log2(err(h)/err(h/2)) on smooth swinging trajectories:
# classic RK4 is 4th order; measured 3.96-4.09 for ORDER_CASES at h = 0.02
# (falling-through-upright trajectories are pre-asymptotic, ~5, at this h).
ORDER_MIN, ORDER_MAX = 3.7, 4.3
# Coarsest RK4 substep of the order test [s].
ORDER_H = 0.02
# Reference tolerance (brief): its error, measured against rtol = atol = 1e-14,
# is 1.1e-12..7.3e-12, below 1e-4 of err(h/4) = 1.7e-7..1.3e-6.
REF_RTOL = REF_ATOL = 1e-12

# One RK4 step on a linear system vs its degree-4 Taylor polynomial: only
# rounding (a few ulps of |x|); measured max |diff| / max|x0| 4.2e-16 -> 1e-14.
RTOL_RK4_LINEAR = 1e-14
#: Seed of the random linear systems of the single-step RK4 test.
SEED_RK4_LINEAR = 11

# model_estimate multiplies by 1 + relative_error: one rounding of the factor and
# one of the product -> at most 2 ulps relative.
RTOL_ESTIMATE = 4.0 * np.finfo(float).eps

#: The paper's Applied Example parameters (g is not printed; 9.81 m/s2 assumed).
PAPER = dict(m2=0.494, l1=0.05, l2=0.2, I1=0.0027, I2=0.0016, g=9.81, c1=0.003, c2=0.001)

POSITIVE_FIELDS = ("m2", "l1", "l2", "I1", "I2", "g")
DAMPING_FIELDS = ("c1", "c2")


# --------------------------------------------------------------------------
# Helpers: symbolic oracles
# --------------------------------------------------------------------------

_PARAM_SYMBOLS = sp.symbols("m2 l1 l2 I1 I2 c1 c2 g", positive=True)
_STATE_SYMBOLS = sp.symbols("theta1 theta2 omega1 omega2", real=True)
_TAU = sp.Symbol("tau", real=True)


def _kinetic(m2, l1, l2, I1, I2, th2, w1, w2):
    """Kinetic energy T of the brief (th2 = 0 upright)."""
    return (
        sp.Rational(1, 2) * (I1 + m2 * l1**2 + m2 * l2**2 * sp.sin(th2) ** 2) * w1**2
        + m2 * l1 * l2 * sp.cos(th2) * w1 * w2
        + sp.Rational(1, 2) * (I2 + m2 * l2**2) * w2**2
    )


@cache
def lagrangian_oracle():
    """Euler-Lagrange equations of L = T - V with dissipation D, derived with sympy.

    Returns a dict of lambdified callables with arguments
    (theta1, theta2, omega1, omega2, tau, m2, l1, l2, I1, I2, c1, c2, g) and
    the symbolic pieces used by the tests.
    """
    m2, l1, l2, I1, I2, c1, c2, g = _PARAM_SYMBOLS
    th1s, th2s, w1s, w2s = _STATE_SYMBOLS
    t = sp.Symbol("t", real=True)
    q1 = sp.Function("q1")(t)
    q2 = sp.Function("q2")(t)
    a1, a2 = sp.symbols("a1 a2", real=True)

    T = _kinetic(m2, l1, l2, I1, I2, q2, q1.diff(t), q2.diff(t))
    V = m2 * g * l2 * sp.cos(q2)
    D = sp.Rational(1, 2) * c1 * q1.diff(t) ** 2 + sp.Rational(1, 2) * c2 * q2.diff(t) ** 2
    L = T - V
    Q = (_TAU, 0)

    # Substitute second derivatives first, then first derivatives, then angles.
    to_plain = [
        (q1.diff(t, 2), a1),
        (q2.diff(t, 2), a2),
        (q1.diff(t), w1s),
        (q2.diff(t), w2s),
        (q1, th1s),
        (q2, th2s),
    ]
    eqs = []
    for qi, Qi in zip((q1, q2), Q):
        qd = qi.diff(t)
        el = L.diff(qd).diff(t) - L.diff(qi) + D.diff(qd) - Qi
        eqs.append(sp.expand(el.subs(to_plain)))
    eqs = sp.Matrix(eqs)  # M a + h(x) - [tau, 0] = 0

    M_el = eqs.jacobian([a1, a2])  # coefficients of the accelerations
    rest = eqs.subs({a1: 0, a2: 0})  # h(x) - [tau, 0]
    f_gen = -rest.subs(_TAU, 0)  # generalized forces without tau
    acc = M_el.LUsolve(-rest)  # accelerations with tau

    T_plain = _kinetic(m2, l1, l2, I1, I2, th2s, w1s, w2s)
    hessian_T = sp.hessian(T_plain, (w1s, w2s))
    energy = T_plain + m2 * g * l2 * sp.cos(th2s)

    args = (*_STATE_SYMBOLS, _TAU, *_PARAM_SYMBOLS)

    def lam(expr):
        return sp.lambdify(args, expr, modules="math")

    return {
        "M_el": M_el,
        "hessian_T": hessian_T,
        "f_gen": f_gen,
        "mass": lam([M_el[0, 0], M_el[0, 1], M_el[1, 1]]),
        "hessian": lam([hessian_T[0, 0], hessian_T[0, 1], hessian_T[1, 0], hessian_T[1, 1]]),
        "forces": lam(list(f_gen)),
        "acc": lam(list(acc)),
        "energy": lam(energy),
    }


def _sym_args(x, tau, p):
    return (*x, tau, p.m2, p.l1, p.l2, p.I1, p.I2, p.c1, p.c2, p.g)


@cache
def paper_eq11():
    """Eq. (11) of the paper typed in exactly as printed, solved for the accelerations.

    Returns the printed mass matrix (sympy and lambdified), callables giving the
    accelerations (theta1'', theta2'') of the printed equation and of the one
    with its left-hand side negated, and the exact Jacobian of the printed
    state equation at x = 0, tau = 0 (a callable of the parameters).
    """
    m2, l1, l2, I1, I2, c1, c2, g = _PARAM_SYMBOLS
    th1, th2, w1, w2 = _STATE_SYMBOLS
    M = sp.Matrix(
        [
            [
                -I1
                - l1**2 * m2
                - l2**2 * m2 / 2
                + sp.Rational(1, 2) * l2**2 * m2 * sp.cos(2 * th2),
                l1 * l2 * m2 * sp.cos(th2),
            ],
            [l1 * l2 * m2 * sp.cos(th2), -I2 - l2**2 * m2],
        ]
    )
    k = sp.Matrix(
        [
            -l2 * m2 * sp.sin(th2) * w2 * (2 * l2 * sp.cos(th2) * w1 + l1 * w2),
            l2**2 * m2 * sp.cos(th2) * sp.sin(th2) * w1**2,
        ]
    )
    gvec = sp.Matrix([0, l2 * m2 * sp.sin(th2) * g])
    u = sp.Matrix([_TAU, 0])
    acc = M.LUsolve(gvec + u - k)  # as printed: M q'' + k = g + u
    acc_corrected = (-M).LUsolve(gvec + u + k)  # LHS negated: -M q'' - k = g + u
    state_rhs = sp.Matrix([w1, w2, acc[0], acc[1]])
    jac0 = state_rhs.jacobian(sp.Matrix(_STATE_SYMBOLS)).subs(
        {th1: 0, th2: 0, w1: 0, w2: 0, _TAU: 0}
    )
    args = (*_STATE_SYMBOLS, _TAU, *_PARAM_SYMBOLS)
    return {
        "M": M,
        "mass": sp.lambdify((th2, *_PARAM_SYMBOLS), M.tolist(), modules="math"),
        "acc": sp.lambdify(args, list(acc), modules="math"),
        "acc_corrected": sp.lambdify(args, list(acc_corrected), modules="math"),
        "jac0": sp.lambdify(_PARAM_SYMBOLS, jac0.tolist(), modules="math"),
    }


def _paper_param_tuple(p):
    return (p.m2, p.l1, p.l2, p.I1, p.I2, p.c1, p.c2, p.g)


def _matrix(m):
    """Full 2x2 array from the (M11, M12, M22) tuple of furuta_model.mass_matrix."""
    m11, m12, m22 = m
    return np.array([[m11, m12], [m12, m22]])


def _random_parameters(rng):
    """A random valid parameter set spanning a few times the paper's values."""
    return PendulumParameters(
        m2=rng.uniform(0.05, 2.0),
        l1=rng.uniform(0.01, 0.5),
        l2=rng.uniform(0.05, 0.5),
        I1=rng.uniform(1e-4, 1e-2),
        I2=rng.uniform(1e-4, 1e-2),
        c1=rng.uniform(0.0, 0.05),
        c2=rng.uniform(0.0, 0.05),
        g=rng.uniform(1.0, 20.0),
    )


def _random_state(rng):
    return (
        rng.uniform(-math.pi, math.pi),
        rng.uniform(-math.pi, math.pi),
        rng.uniform(-10.0, 10.0),
        rng.uniform(-10.0, 10.0),
    )


def _central_jacobian(f, x0, h):
    """4x4 Jacobian of f at x0 by central differences with step h."""
    x0 = np.asarray(x0, dtype=float)
    J = np.zeros((4, 4))
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        J[:, i] = (np.array(f(tuple(x0 + e))) - np.array(f(tuple(x0 - e)))) / (2.0 * h)
    return J


def _upright_rate(p):
    """Closed-form |eigenvalue| of the theta2 motion linearised about theta2 = 0.

    M0 q'' = [0, m2 g l2 theta2] with M0 = M(0) gives
    theta2'' = (M0^-1)_22 m2 g l2 theta2 = (M0_11 / det M0) m2 g l2 theta2.
    """
    a = p.I1 + p.m2 * p.l1**2
    det = a * (p.I2 + p.m2 * p.l2**2) - (p.m2 * p.l1 * p.l2) ** 2
    return math.sqrt(p.m2 * p.g * p.l2 * a / det)


# --------------------------------------------------------------------------
# 1. Symbolic oracle
# --------------------------------------------------------------------------


def _symbolic_samples():
    rng = np.random.default_rng(SEED_SYMBOLIC)
    return [
        (_random_state(rng), rng.uniform(-1.0, 1.0), _random_parameters(rng))
        for _ in range(N_SYMBOLIC)
    ]


def test_mass_matrix_is_hessian_of_kinetic_energy_symbolically():
    """The q'' coefficients of the Euler-Lagrange equations equal d2T/dw2 exactly."""
    oracle = lagrangian_oracle()
    diff = sp.simplify(oracle["M_el"] - oracle["hessian_T"])
    assert diff == sp.zeros(2, 2)


def test_mass_matrix_matches_lagrangian_and_is_positive_definite():
    """mass_matrix equals the Lagrangian's M and Hessian of T, and is SPD."""
    oracle = lagrangian_oracle()
    got, want, hess = [], [], []
    for x, tau, p in _symbolic_samples():
        got.append(fm.mass_matrix(x[1], p))
        want.append(oracle["mass"](*_sym_args(x, tau, p)))
        hess.append(oracle["hessian"](*_sym_args(x, tau, p)))
    got, want, hess = np.array(got), np.array(want), np.array(hess)
    assert_allclose(got, want, rtol=RTOL_SYMBOLIC, atol=0.0)
    assert_allclose(got[:, [0, 1, 1, 2]], hess, rtol=RTOL_SYMBOLIC, atol=0.0)
    min_eig = np.array([np.linalg.eigvalsh(_matrix(m)).min() for m in got])
    assert np.all(min_eig > 0.0), f"not positive definite: min eigenvalue {min_eig.min()}"


def test_generalized_forces_match_lagrangian():
    """generalized_forces equals -(Coriolis/centrifugal - gravity + damping) from sympy."""
    oracle = lagrangian_oracle()
    got, want, scale = [], [], []
    for x, tau, p in _symbolic_samples():
        got.append(fm.generalized_forces(x, p))
        want.append(oracle["forces"](*_sym_args(x, tau, p)))
        scale.append(max(1.0, np.max(np.abs(want[-1]))))
    got, want = np.array(got), np.array(want)
    assert_allclose(got, want, rtol=RTOL_SYMBOLIC, atol=ATOL_SYMBOLIC_SCALE * max(scale))


def test_accelerations_match_lagrangian():
    """accelerations(x, tau, p) solves the sympy Euler-Lagrange equations."""
    oracle = lagrangian_oracle()
    got, want = [], []
    for x, tau, p in _symbolic_samples():
        got.append(fm.accelerations(x, tau, p))
        want.append(oracle["acc"](*_sym_args(x, tau, p)))
        assert_array_equal(fm.dynamics(x, tau, p), (x[2], x[3], *got[-1]))
    got, want = np.array(got), np.array(want)
    assert_allclose(got, want, rtol=RTOL_ACCEL, atol=ATOL_SYMBOLIC_SCALE * np.max(np.abs(want)))


def test_energy_matches_lagrangian():
    """energy(x, p) equals T + V of the brief (V = m2 g l2 cos theta2)."""
    oracle = lagrangian_oracle()
    got, want = [], []
    for x, tau, p in _symbolic_samples():
        got.append(fm.energy(x, p))
        want.append(oracle["energy"](*_sym_args(x, tau, p)))
    assert_allclose(got, want, rtol=RTOL_SYMBOLIC, atol=ATOL_SYMBOLIC_SCALE * np.max(np.abs(want)))


# --------------------------------------------------------------------------
# 2. Paper erratum: Eq. (11) as printed
# --------------------------------------------------------------------------

PAPER_ANGLES = (-3.0, -1.2, -0.3, 0.0, 0.4, 1.0, math.pi / 2, 2.5)


def test_paper_defaults_are_the_applied_example():
    """PendulumParameters() carries the paper's Applied Example values."""
    p = PendulumParameters()
    assert_allclose([getattr(p, k) for k in PAPER], list(PAPER.values()), rtol=0, atol=0)


def test_printed_mass_matrix_is_negative_definite():
    """Eq. (11)'s printed mass matrix is negative definite at the paper's parameters."""
    p = PendulumParameters(**PAPER)
    mass = paper_eq11()["mass"]
    for th2 in PAPER_ANGLES:
        eig = np.linalg.eigvalsh(np.array(mass(th2, *_paper_param_tuple(p)), dtype=float))
        assert np.all(eig < 0.0), f"theta2={th2}: eigenvalues {eig}"


def test_printed_mass_matrix_is_minus_project_mass_with_l1_flipped():
    """M_printed(theta2) = -M_project(theta2; l1 -> -l1) = -S M_project S, S = diag(-1, 1)."""
    p = PendulumParameters(**PAPER)
    # l1 < 0 is a sign convention, not a length: PendulumParameters rightly
    # rejects it, so hand mass_matrix a plain namespace.
    p_flipped = SimpleNamespace(**{**vars(p), "l1": -PAPER["l1"]})
    S = np.diag([-1.0, 1.0])
    mass = paper_eq11()["mass"]
    for th2 in PAPER_ANGLES:
        printed = np.array(mass(th2, *_paper_param_tuple(p)), dtype=float)
        assert_allclose(
            printed, -_matrix(fm.mass_matrix(th2, p_flipped)), rtol=RTOL_SYMBOLIC, atol=0.0
        )
        # theta1 -> -theta1 is the congruence S M S; same statement, valid parameters.
        assert_allclose(
            printed, -S @ _matrix(fm.mass_matrix(th2, p)) @ S, rtol=RTOL_SYMBOLIC, atol=0.0
        )


def test_printed_eq11_is_project_model_hanging_and_corrected_is_l1_flipped():
    """Whole printed Eq. (11) vs the project model (undamped, random states).

    * As printed it is the project's model in hanging coordinates:
      acc_printed(theta2, tau) = acc_project(theta2 + pi, -tau).
    * With its left-hand side negated (-M q'' - k = g + [tau, 0]) it is the
      project's model with l1 -> -l1.
    """
    p = PendulumParameters(**PAPER).with_values(c1=0.0, c2=0.0)
    p_flipped = SimpleNamespace(**{**vars(p), "l1": -PAPER["l1"]})
    eq11 = paper_eq11()
    rng = np.random.default_rng(SEED_SYMBOLIC + 1)
    printed, hanging, corrected, flipped = [], [], [], []
    for _ in range(50):
        x = _random_state(rng)
        tau = rng.uniform(-0.5, 0.5)
        args = (*x, tau, *_paper_param_tuple(p))
        printed.append(eq11["acc"](*args))
        hanging.append(fm.accelerations((x[0], x[1] + math.pi, x[2], x[3]), -tau, p))
        corrected.append(eq11["acc_corrected"](*args))
        flipped.append(fm.accelerations(x, tau, p_flipped))
    assert_allclose(
        hanging, printed, rtol=RTOL_ACCEL, atol=ATOL_SYMBOLIC_SCALE * np.max(np.abs(printed))
    )
    assert_allclose(
        flipped, corrected, rtol=RTOL_ACCEL, atol=ATOL_SYMBOLIC_SCALE * np.max(np.abs(corrected))
    )


def test_linearised_printed_eq11_oscillates_while_project_model_is_unstable():
    """About theta2 = 0 (tau = 0) the printed Eq. (11) is a hanging pendulum.

    Printed: eigenvalues {0, 0, +-i w}, purely oscillatory, w from the closed form.
    Project: {0, 0, +-lambda} with lambda = w > 0 real (undamped); a positive real
    eigenvalue remains with the paper's damping.
    """
    p = PendulumParameters(**PAPER)
    rate = _upright_rate(p)

    jac_printed = np.array(paper_eq11()["jac0"](*_paper_param_tuple(p)), dtype=float)
    eig_printed = np.linalg.eigvals(jac_printed)
    assert_allclose(eig_printed.real, 0.0, atol=ATOL_REAL_PART)
    assert_allclose(
        np.sort(np.abs(eig_printed.imag)),
        [0.0, 0.0, rate, rate],
        rtol=RTOL_LINEARISATION,
        atol=ATOL_REAL_PART,
    )

    undamped = p.with_values(c1=0.0, c2=0.0)
    jac_project = _central_jacobian(
        lambda x: fm.dynamics(x, 0.0, undamped), np.zeros(4), FD_STEP_LINEARISATION
    )
    eig_project = np.linalg.eigvals(jac_project)
    assert_allclose(eig_project.imag, 0.0, atol=ATOL_REAL_PART)
    assert_allclose(
        np.sort(eig_project.real),
        [-rate, 0.0, 0.0, rate],
        rtol=RTOL_LINEARISATION,
        atol=ATOL_REAL_PART,
    )

    jac_damped = _central_jacobian(
        lambda x: fm.dynamics(x, 0.0, p), np.zeros(4), FD_STEP_LINEARISATION
    )
    eig_damped = np.linalg.eigvals(jac_damped)
    unstable = eig_damped[eig_damped.real > 0.0]
    assert unstable.size == 1, f"eigenvalues {eig_damped}"
    assert_allclose(unstable.imag, 0.0, atol=ATOL_REAL_PART)
    assert_allclose(unstable.real, rate, rtol=RTOL_DAMPED_RATE)


# --------------------------------------------------------------------------
# 3. Energy conservation (c = 0, tau = 0)
# --------------------------------------------------------------------------

#: Non-trivial initial states (theta1, theta2, omega1, omega2) for the energy test.
ENERGY_STATES = (
    (0.0, 1.0, 2.0, 0.0),
    (0.0, 1.0, 0.0, 0.0),
    (0.0, 0.5, 5.0, -2.0),
    (0.3, 2.5, -3.0, 1.0),
)
ENERGY_STEP = 0.01  # communication step [s]
ENERGY_DURATION = 10.0  # [s]


def _max_energy_drift(x0, max_substep):
    """max_t |E(t) - E(0)| / |E(0)| over ENERGY_DURATION with advance()."""
    p = PendulumParameters().with_values(c1=0.0, c2=0.0)
    x = tuple(x0)
    e0 = fm.energy(x, p)
    drift = 0.0
    for _ in range(round(ENERGY_DURATION / ENERGY_STEP)):
        x = fm.advance(x, 0.0, p, ENERGY_STEP, max_substep=max_substep)
        drift = max(drift, abs(fm.energy(x, p) - e0) / abs(e0))
    return drift


@pytest.mark.parametrize("x0", ENERGY_STATES)
def test_energy_is_conserved_without_damping(x0):
    """RK4 at 200 Hz keeps the undamped, unforced energy within ENERGY_DRIFT_RTOL."""
    drift = _max_energy_drift(x0, fm.MAX_SUBSTEP)
    assert_allclose(drift, 0.0, atol=ENERGY_DRIFT_RTOL)


@pytest.mark.parametrize("x0", ENERGY_STATES)
def test_energy_drift_is_fourth_order(x0):
    """Halving the substep shrinks the energy drift by about 2^4 or more."""
    coarse = _max_energy_drift(x0, fm.MAX_SUBSTEP)
    fine = _max_energy_drift(x0, fm.MAX_SUBSTEP / 2)
    assert coarse / fine >= MIN_DRIFT_RATIO, (
        f"drift {coarse:.3e} -> {fine:.3e}, ratio {coarse / fine:.2f}"
    )


# --------------------------------------------------------------------------
# 4. Power balance (exact identity with damping and torque)
# --------------------------------------------------------------------------


def test_power_balance():
    """grad(energy) . dynamics = tau*omega1 - c1*omega1^2 - c2*omega2^2."""
    rng = np.random.default_rng(SEED_POWER)
    got, want, scale, damping = [], [], [], []
    for _ in range(N_POWER):
        p = _random_parameters(rng)
        x = np.array(_random_state(rng))
        tau = rng.uniform(-1.0, 1.0)
        xdot = np.array(fm.dynamics(tuple(x), tau, p))
        grad = np.zeros(4)
        for i in range(4):
            e = np.zeros(4)
            e[i] = FD_STEP_POWER
            grad[i] = (fm.energy(tuple(x + e), p) - fm.energy(tuple(x - e), p)) / (
                2 * FD_STEP_POWER
            )
        terms = grad * xdot
        got.append(terms.sum())
        want.append(tau * x[2] - p.c1 * x[2] ** 2 - p.c2 * x[3] ** 2)
        scale.append(np.abs(terms).sum())
        damping.append(p.c1 * x[2] ** 2 + p.c2 * x[3] ** 2)
    got, want, scale, damping = map(np.array, (got, want, scale, damping))
    # Per sample: |got - want| <= RTOL_POWER * (sum of |terms|).
    assert_allclose((got - want) / scale, 0.0, atol=RTOL_POWER)
    # The damping power is far above the tolerance, so a wrong damping sign fails.
    assert np.median(damping / scale) > 100.0 * RTOL_POWER


# --------------------------------------------------------------------------
# 5. RK4 order against solve_ivp
# --------------------------------------------------------------------------

#: Smooth swinging trajectories (x0, constant tau [N.m]) with the paper's damping.
ORDER_CASES = (
    ((0.1, 2.4, -1.5, 1.5), -0.05),
    ((0.0, 2.8, 0.5, -2.0), 0.03),
    ((0.0, 2.5, 1.0, -1.0), 0.1),
)


@pytest.mark.parametrize("x0, tau", ORDER_CASES)
def test_rk4_observed_order(x0, tau):
    """log2(err(h)/err(h/2)) is within [ORDER_MIN, ORDER_MAX] for h, h/2, h/4."""
    p = PendulumParameters()
    ref = solve_ivp(
        lambda t, y: fm.dynamics(y, tau, p),
        (0.0, 1.0),
        x0,
        method="DOP853",
        rtol=REF_RTOL,
        atol=REF_ATOL,
    ).y[:, -1]
    errs = [
        np.max(np.abs(np.array(fm.advance(x0, tau, p, 1.0, max_substep=h)) - ref))
        for h in (ORDER_H, ORDER_H / 2, ORDER_H / 4)
    ]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders >= ORDER_MIN) & (orders <= ORDER_MAX)), (
        f"errors {errs}, observed orders {orders}"
    )


def test_rk4_step_is_taylor_polynomial_on_linear_system():
    """On x' = A x one classic RK4 step is exactly (I + hA + ... + (hA)^4/24) x."""
    rng = np.random.default_rng(SEED_RK4_LINEAR)
    for _ in range(20):
        A = rng.normal(size=(4, 4))
        x0 = rng.normal(size=4)
        h = rng.uniform(0.001, 0.1)
        hA = h * A
        taylor = np.eye(4) + hA + hA @ hA / 2 + hA @ hA @ hA / 6 + hA @ hA @ hA @ hA / 24
        got = fm.rk4_step(lambda y, A=A: tuple(A @ np.array(y)), tuple(x0), h)
        assert_allclose(got, taylor @ x0, rtol=0.0, atol=RTOL_RK4_LINEAR * np.max(np.abs(x0)))


# --------------------------------------------------------------------------
# 6. substep_count and advance
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "step, expected",
    [
        (0.01, 2),
        (0.005, 1),
        (0.001, 1),
        (0.035, 7),  # 0.035 / 0.005 = 7.000000000000001 in binary
        (0.015, 3),
        (0.0051, 2),
    ],
)
def test_substep_count(step, expected):
    """Smallest n with step / n <= MAX_SUBSTEP, robust to float rounding."""
    assert fm.substep_count(step) == expected


@pytest.mark.parametrize(
    "ratio, expected",
    [
        (1000 * (1 + 0.5e-9), 1000),  # within the slack of 1e-9 relative: rounded down
        (1000 * (1 + 2e-9), 1001),  # beyond it: one substep more
        (1 + 0.5e-9, 1),
        (1 + 1.5e-9, 2),  # near 1 the slack is 1e-9 absolute
        (0.5, 1),
    ],
)
def test_substep_count_slack_is_relative_to_the_larger_of_one_and_the_ratio(ratio, expected):
    """The rounding slack (integrator.py) is 1e-9 of max(1, step / MAX_SUBSTEP)."""
    assert fm.substep_count(ratio * fm.MAX_SUBSTEP) == expected


@pytest.mark.parametrize("step", [0.0, -1.0, math.nan, math.inf])
def test_substep_count_rejects_invalid_steps(step):
    """Zero, negative and non-finite steps raise ValueError."""
    with pytest.raises(ValueError, match="step"):
        fm.substep_count(step)


def test_advance_is_two_rk4_substeps_bit_for_bit():
    """advance(x, tau, p, 0.01) == rk4_step(rk4_step(x, 0.005), 0.005) exactly."""
    p = PendulumParameters()
    # theta1 = 0 so that the last bits of every increment show in the result.
    x0, tau = (0.0, 0.4, -1.0, 2.0), 0.07

    def deriv(y):
        return fm.dynamics(y, tau, p)

    expected = fm.rk4_step(deriv, fm.rk4_step(deriv, x0, 0.005), 0.005)
    assert_array_equal(fm.advance(x0, tau, p, 0.01), expected)


# --------------------------------------------------------------------------
# 7. PendulumParameters validation
# --------------------------------------------------------------------------


def _names_field(message, name):
    return re.search(rf"\b{re.escape(name)}\b", message) is not None


@pytest.mark.parametrize("name", POSITIVE_FIELDS)
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_positive_parameters_reject_invalid(name, value):
    """m2 l1 l2 I1 I2 g must be finite and > 0; the message names the field."""
    with pytest.raises(ParameterError) as info:
        PendulumParameters(**{name: value})
    assert _names_field(str(info.value), name), str(info.value)
    with pytest.raises(ParameterError):
        PendulumParameters().with_values(**{name: value})


@pytest.mark.parametrize("name", DAMPING_FIELDS)
def test_damping_accepts_zero(name):
    """c1 and c2 may be zero (undamped plant)."""
    assert getattr(PendulumParameters(**{name: 0.0}), name) == 0.0


@pytest.mark.parametrize("name", DAMPING_FIELDS)
@pytest.mark.parametrize("value", [-1e-6, -1.0, math.nan, math.inf])
def test_damping_rejects_invalid(name, value):
    """c1 and c2 must be finite and >= 0; the message names the field."""
    with pytest.raises(ParameterError) as info:
        PendulumParameters(**{name: value})
    assert _names_field(str(info.value), name), str(info.value)


@pytest.mark.parametrize("value", [True, False, "0.5", None])
def test_parameters_and_states_refuse_bools_and_text(value):
    """A bool (an int in Python) or a text is not a parameter value nor a state value."""
    with pytest.raises(ParameterError) as info:
        PendulumParameters(m2=value)
    assert str(info.value) == f"parameter m2 must be a real number, got {value!r}"
    with pytest.raises(ParameterError) as info:
        check_state((0.0, value, 0.0, 0.0))
    assert str(info.value) == f"initial state theta2 must be a finite number, got {value!r}"
    assert check_state((0, 1, 0.5, -2)) == (0.0, 1.0, 0.5, -2.0)  # ints are numbers


def test_with_values_rejects_unknown_name():
    """with_values(m3=...) raises ParameterError naming 'm3' and the known names."""
    with pytest.raises(ParameterError) as info:
        PendulumParameters().with_values(m3=1.0)
    assert str(info.value) == (
        "unknown plant parameter 'm3'; "
        "known: m2, l1, l2, I1, I2, c1, c2, g, tau_max, fc1, fc2, omega_c"
    )


def test_model_estimate_scales_uncertain_parameters():
    """model_estimate(0.15): x1.15 on m2 l1 l2 I1 I2, g kept, c1 = c2 = 0."""
    p = PendulumParameters()
    est = p.model_estimate(0.15)
    names = ("m2", "l1", "l2", "I1", "I2")
    assert_allclose(
        [getattr(est, n) for n in names],
        [1.15 * getattr(p, n) for n in names],
        rtol=RTOL_ESTIMATE,
        atol=0.0,
    )
    assert est.g == p.g
    assert (est.c1, est.c2) == (0.0, 0.0)
    assert p.c1 > 0.0 and p.c2 > 0.0  # the original is unchanged (frozen copy)


def test_model_estimate_without_error_is_the_undamped_plant():
    """No relative error given: the parameters of the plant itself, damping set to 0."""
    p = PendulumParameters(m2=0.3, l1=0.07, I2=0.002, c1=0.01)
    assert p.model_estimate() == p.with_values(c1=0.0, c2=0.0)
    assert p.model_estimate(l2=0.1).l2 == pytest.approx(1.1 * p.l2, rel=RTOL_ESTIMATE)
    assert p.model_estimate(l2=0.1).m2 == p.m2  # the others without error


@pytest.mark.parametrize("err", [-1.0, -1.5, math.nan, math.inf])
def test_model_estimate_rejects_invalid_error(err):
    """A relative error <= -1 or non-finite raises ParameterError."""
    with pytest.raises(ParameterError):
        PendulumParameters().model_estimate(err)


def test_the_parameter_field_helper_files_each_argument_under_its_key():
    """``_param`` builds every field of PendulumParameters (at import, where a mutation
    tester cannot switch a mutant on): called here, its default and each metadata key are
    checked, and so is the rule that a parameter is positive unless told otherwise."""
    from dataclasses import fields

    from furuta_model.parameters import _param

    f = _param(0.25, "kg", "m_x", "a mass")
    assert f.default == 0.25
    assert dict(f.metadata) == {
        "unit": "kg",
        "symbol": "m_x",
        "description": "a mass",
        "range": "positive",
    }
    g = _param(0.0, "N.m.s/rad", "c_x", "a damping", valid="nonnegative")
    assert g.default == 0.0 and g.metadata["range"] == "nonnegative"
    with pytest.raises(ValueError, match="unknown parameter range 'finite'"):
        _param(0.0, "N.m", "x", "a torque", valid="finite")
    # Every field of the dataclass carries exactly these keys (parameter_info reads them),
    # and its range is one a code generator can look up.
    assert all(
        set(f.metadata) == {"unit", "symbol", "description", "range"}
        for f in fields(fm.PendulumParameters)
    )
    assert all(f.metadata["range"] in fm.RANGES for f in fields(fm.PendulumParameters))


#: The range each field declares, written out from the issue (not read from the code).
DECLARED_RANGES = {
    "m2": "positive",
    "l1": "positive",
    "l2": "positive",
    "I1": "positive",
    "I2": "positive",
    "c1": "nonnegative",
    "c2": "nonnegative",
    "g": "positive",
    "tau_max": "positive_or_inf",
    "fc1": "nonnegative",
    "fc2": "nonnegative",
    "omega_c": "positive",
}


def test_each_field_declares_its_range():
    """The metadata states the issue's range of every field, the defaults are in it."""
    assert {n: fm.parameter_info(n)["range"] for n in fm.parameter_names()} == DECLARED_RANGES
    defaults = PendulumParameters()
    assert defaults.tau_max == math.inf
    assert (defaults.fc1, defaults.fc2, defaults.omega_c) == (0.0, 0.0, 0.01)


@pytest.mark.parametrize(
    "kind, value, admitted",
    [
        ("positive", 1e-300, True),
        ("positive", 0.0, False),
        ("positive", -0.0, False),
        ("positive", math.inf, False),
        ("positive", math.nan, False),
        ("nonnegative", 0.0, True),
        ("nonnegative", -0.0, True),
        ("nonnegative", -1e-300, False),
        ("nonnegative", math.inf, False),
        ("nonnegative", math.nan, False),
        ("positive_or_inf", math.inf, True),
        ("positive_or_inf", 1e-300, True),
        ("positive_or_inf", 0.0, False),
        ("positive_or_inf", -math.inf, False),
        ("positive_or_inf", math.nan, False),
    ],
)
def test_a_range_admits_what_its_name_says(kind, value, admitted):
    """The ranges as data: bound, inclusive, inf allowed; NaN never admitted."""
    assert fm.RANGES[kind].admits(value) is admitted


@pytest.mark.parametrize("value", [0.5, 1e-3, math.inf])
def test_tau_max_takes_a_positive_limit_or_inf(value):
    assert PendulumParameters(tau_max=value).tau_max == value


@pytest.mark.parametrize("value", [0.0, -0.2, -math.inf, math.nan])
def test_tau_max_refuses_zero_negative_and_nan(value):
    """tau_max must be > 0 or inf; the message names the field, its unit and the rule."""
    with pytest.raises(ParameterError) as info:
        PendulumParameters(tau_max=value)
    assert str(info.value) == (
        "parameter tau_max (actuator torque limit, the applied torque is tau clipped to "
        f"+-tau_max) must be > 0 (inf: no limit) [N.m], got {value!r}"
    )


@pytest.mark.parametrize("name", ["fc1", "fc2"])
@pytest.mark.parametrize("value", [-1e-9, -1.0, math.nan, math.inf])
def test_coulomb_friction_refuses_negative_and_non_finite(name, value):
    with pytest.raises(ParameterError) as info:
        PendulumParameters(**{name: value})
    assert _names_field(str(info.value), name), str(info.value)
    assert PendulumParameters(**{name: 0.0}) == PendulumParameters()


@pytest.mark.parametrize("value", [0.0, -0.01, math.nan, math.inf])
def test_omega_c_must_be_finite_and_positive(value):
    with pytest.raises(ParameterError) as info:
        PendulumParameters(omega_c=value)
    assert _names_field(str(info.value), "omega_c"), str(info.value)


def test_the_paper_fields_keep_their_messages():
    """The messages of the paper's fields are those of before the range metadata."""
    with pytest.raises(ParameterError) as info:
        PendulumParameters(m2=0.0)
    assert str(info.value) == "parameter m2 (pendulum mass) must be > 0 [kg], got 0.0"
    with pytest.raises(ParameterError) as info:
        PendulumParameters(c1=-1.0)
    assert str(info.value) == (
        "parameter c1 (viscous damping of the base joint) must be >= 0 [N.m.s/rad], got -1.0"
    )
    with pytest.raises(ParameterError) as info:
        PendulumParameters(g=math.inf)
    assert str(info.value) == "parameter g must be finite, got inf"


def test_model_estimate_drops_the_friction_and_keeps_the_actuator():
    """The model knows tau_max and omega_c; fc1, fc2 are unmodelled like c1, c2."""
    p = PendulumParameters(tau_max=0.2, fc1=0.004, fc2=0.0003, omega_c=0.05)
    est = p.model_estimate(0.15)
    assert (est.tau_max, est.omega_c) == (0.2, 0.05)
    assert (est.fc1, est.fc2, est.c1, est.c2) == (0.0, 0.0, 0.0, 0.0)
