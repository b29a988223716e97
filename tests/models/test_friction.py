"""The plant beyond the paper: torque limit and tanh-smoothed Coulomb friction.

Oracles, none of them the code under test:

* the independent sympy derivation of ``tests/golden/generate_golden.py``
  (:func:`derive_friction_equations`: the Euler-Lagrange equations with the
  generalized forces Q = (tau_a - c1 w1 - fc1 tanh(w1/omega_c),
  -c2 w2 - fc2 tanh(w2/omega_c)), tau_a clipped with min/max);
* the work of friction: E(t) - E(0) = -int (fc1 w1 tanh(w1/omega_c)
  + fc2 w2 tanh(w2/omega_c)) dt along an RK4 trajectory, the integral by
  composite Simpson;
* the closed-form creep rate omega_c atanh(tau/fc) of a joint under a constant
  torque below its friction level (the statement of the dynamics docstring);
* the paper model's expressions written out in today's order of operations,
  which the defaults must reproduce bit for bit, and identities of the
  trajectory (a torque above the limit is the limit, exactly).
"""

from __future__ import annotations

import math
import struct

import furuta_model as fm
import numpy as np
import pytest
from furuta_model import PendulumParameters
from numpy.testing import assert_allclose, assert_array_equal

#: Seed of the random states, torques and parameter sets of the symbolic test.
SEED_SYMBOLIC = 20250301
#: Number of random samples of the symbolic test.
N_SYMBOLIC = 300
#: Seed of the random states of the bit-identity tests.
SEED_BITS = 5

# Same equations, sympy's order of operations against the project's, float64:
# measured max relative deviation 8.7e-15 (f) and 1.3e-14 (accelerations, a 2x2
# solve) away from zeros -> 1e-12, as in test_dynamics.
RTOL_SYMBOLIC = 1e-12
# Floor for entries that cancel to ~0, times the batch's largest |value|:
# measured 4.2e-16 (f), 7.4e-16 (a) -> 1e-13.
ATOL_SYMBOLIC_SCALE = 1e-13

# Work of friction: RK4 (the trajectory) and composite Simpson (the integral
# of the power) are both 4th order.  At the plant's own substep of 5 ms the
# measured |E(T) - E(0) + W| / |E(T) - E(0)| is <= 7.2e-5 for WORK_STATES; at
# WORK_STEP = 5 ms / 16 the asymptotic 16^-4 would give 1.1e-9, measured
# <= 5.6e-9 (a rate's zero crossing, where tanh(w/omega_c) turns within
# ~omega_c/|w'| ~ 0.2 ms, is not yet in the asymptotic range) -> 1e-7.  A
# friction torque 1 % off changes the work by 1e-2.
WORK_STEP = 0.005 / 16
WORK_DURATION = 4.0  # [s], a whole number of WORK_STEPs, even
WORK_RTOL = 1e-7
#: Initial states (theta1, theta2, omega1, omega2) of the work test: swings
#: through upright and hanging, one from rest (both rates cross zero often).
WORK_STATES = ((0.0, 2.0, 3.0, -1.0), (0.0, 1.0, 0.0, 0.0), (0.3, 2.5, -3.0, 1.0))
#: Friction of the work test [N.m]: of the order of a geared base and a pendulum bearing.
WORK_FRICTION = dict(fc1=0.005, fc2=0.001)

# Creep: at the steady state every derivative but theta1' is ~0, where one RK4
# step maps the state to itself up to rounding.  The slowest transient, the
# pendulum's swing that the base's start excites, decays by a decade per ~1 s
# (measured); after CREEP_DURATION it is below rounding, and the measured
# relative deviation of omega1 from omega_c atanh(tau/fc1) is <= 7e-16 -> 1e-12.
CREEP_RTOL = 1e-12
CREEP_DURATION = 12.5  # [s]
CREEP_STEP = 0.01  # communication step of advance() [s]
# For tau/fc = 0.1 the viscous reading of the docstring, omega = tau omega_c / fc,
# is atanh's first term: off by x^2/3 = 0.33 % -> 0.5 %.
VISCOUS_READING_RTOL = 0.005

#: The paper's Applied Example plant.
PAPER = PendulumParameters()


def _random_friction_parameters(rng):
    """A random valid plant with a finite torque limit and friction on."""
    return PendulumParameters(
        m2=rng.uniform(0.05, 2.0),
        l1=rng.uniform(0.01, 0.5),
        l2=rng.uniform(0.05, 0.5),
        I1=rng.uniform(1e-4, 1e-2),
        I2=rng.uniform(1e-4, 1e-2),
        c1=rng.uniform(0.0, 0.05),
        c2=rng.uniform(0.0, 0.05),
        g=rng.uniform(1.0, 20.0),
        tau_max=rng.uniform(0.05, 2.0),
        fc1=rng.uniform(1e-4, 0.05),
        fc2=rng.uniform(1e-4, 0.05),
        omega_c=10.0 ** rng.uniform(-3.0, 0.0),
    )


def _random_rates(rng, omega_c):
    """Rates across the friction's smooth region (|w| ~ omega_c) and beyond it."""
    if rng.uniform() < 0.5:
        return rng.normal(0.0, 2.0 * omega_c, size=2)
    return rng.uniform(-10.0, 10.0, size=2)


def _oracle_args(x, p):
    return (x[1], x[2], x[3])


# --------------------------------------------------------------------------
# 1. The independent derivation, friction and limit on
# --------------------------------------------------------------------------


def test_dynamics_with_friction_and_limit_match_the_independent_derivation(
    golden_friction_equations,
):
    """Accelerations (commanded torque, often beyond the limit) and generalized forces."""
    accel, force = golden_friction_equations
    rng = np.random.default_rng(SEED_SYMBOLIC)
    got_a, want_a, got_f, want_f = [], [], [], []
    clipped = 0
    for _ in range(N_SYMBOLIC):
        p = _random_friction_parameters(rng)
        w1, w2 = _random_rates(rng, p.omega_c)
        x = (rng.uniform(-math.pi, math.pi), rng.uniform(-math.pi, math.pi), w1, w2)
        tau = rng.uniform(-3.0, 3.0)
        clipped += abs(tau) > p.tau_max
        got_a.append(fm.accelerations(x, tau, p))
        want_a.append(
            accel(
                x[1],
                x[2],
                x[3],
                tau,
                p.m2,
                p.l1,
                p.l2,
                p.I1,
                p.I2,
                p.c1,
                p.c2,
                p.g,
                p.fc1,
                p.fc2,
                p.omega_c,
                p.tau_max,
            )
        )
        got_f.append(fm.generalized_forces(x, p))
        want_f.append(
            force(x[1], x[2], x[3], p.m2, p.l1, p.l2, p.c1, p.c2, p.g, p.fc1, p.fc2, p.omega_c)
        )
    # Both sides of the limit are exercised.
    assert N_SYMBOLIC // 4 < clipped < 3 * N_SYMBOLIC // 4, clipped
    for got, want in ((got_f, want_f), (got_a, want_a)):
        want = np.array(want, dtype=float)
        assert_allclose(
            got, want, rtol=RTOL_SYMBOLIC, atol=ATOL_SYMBOLIC_SCALE * np.max(np.abs(want))
        )


def test_the_friction_is_what_separates_the_two_derivations(golden_friction_equations):
    """With fc = 0 the friction derivation is the paper's plant (the golden CSVs' one), and
    switching the friction on moves the forces by about fc: the test above can fail."""
    _, force = golden_friction_equations
    x = (0.0, 0.7, 0.3, -0.02)
    p = PAPER.with_values(fc1=0.01, fc2=0.002)
    paper_f = force(
        x[1],
        x[2],
        x[3],
        PAPER.m2,
        PAPER.l1,
        PAPER.l2,
        PAPER.c1,
        PAPER.c2,
        PAPER.g,
        0.0,
        0.0,
        PAPER.omega_c,
    )
    assert_allclose(fm.generalized_forces(x, PAPER), paper_f, rtol=RTOL_SYMBOLIC)
    shift = np.subtract(fm.generalized_forces(x, p), fm.generalized_forces(x, PAPER))
    # tanh(30) = 1 to 1e-26, tanh(-2) = -0.964: the friction opposes each rate.
    assert_allclose(shift, [-0.01, 0.002 * math.tanh(2.0)], rtol=1e-12)


# --------------------------------------------------------------------------
# 2. The friction's work: the energy decays at the rate friction does work
# --------------------------------------------------------------------------


def _friction_power(xs, p):
    w1, w2 = xs[:, 2], xs[:, 3]
    return p.fc1 * w1 * np.tanh(w1 / p.omega_c) + p.fc2 * w2 * np.tanh(w2 / p.omega_c)


def _simpson(values, h):
    """Composite Simpson's rule on an odd number of equally spaced samples."""
    assert len(values) % 2 == 1
    return (
        h / 3.0 * (values[0] + values[-1] + 4.0 * values[1:-1:2].sum() + 2.0 * values[2:-1:2].sum())
    )


@pytest.mark.parametrize("x0", WORK_STATES)
def test_energy_decays_by_the_work_of_the_coulomb_friction(x0):
    """c1 = c2 = 0, tau = 0: E(T) - E(0) = -int_0^T P_friction dt."""
    p = PAPER.with_values(c1=0.0, c2=0.0, **WORK_FRICTION)
    n = round(WORK_DURATION / WORK_STEP)
    xs = [tuple(x0)]
    for _ in range(n):
        xs.append(fm.advance(xs[-1], 0.0, p, WORK_STEP, max_substep=WORK_STEP))
    xs = np.array(xs)
    work = _simpson(_friction_power(xs, p), WORK_STEP)
    loss = fm.energy(tuple(xs[-1]), p) - fm.energy(tuple(xs[0]), p)
    assert loss < 0.0 and work > 0.0
    assert_allclose(loss, -work, rtol=WORK_RTOL)


def _energy_gradient(x, p):
    """(dE/dtheta2, dE/dw1, dE/dw2) of E = T + V, T and V of the Lagrangian, by hand."""
    _, th2, w1, w2 = x
    S, C = math.sin(th2), math.cos(th2)
    m11 = p.I1 + p.m2 * p.l1**2 + p.m2 * p.l2**2 * S**2
    m12 = p.m2 * p.l1 * p.l2 * C
    m22 = p.I2 + p.m2 * p.l2**2
    d_theta2 = (
        p.m2 * p.l2**2 * S * C * w1**2 - p.m2 * p.l1 * p.l2 * S * w1 * w2 - p.m2 * p.g * p.l2 * S
    )
    return d_theta2, m11 * w1 + m12 * w2, m12 * w1 + m22 * w2


def test_the_power_of_the_friction_is_exact_at_every_state():
    """dE/dt = tau_a w1 - c1 w1^2 - c2 w2^2 - P_friction along dynamics(), by the chain rule.

    Rates in the friction's smooth region (|w| ~ omega_c, where it is a damper)
    and beyond it; torques beyond the limit (tau_a is the clipped one).
    """
    rng = np.random.default_rng(SEED_SYMBOLIC + 1)
    # Exact identity up to rounding of sums of terms ~|M w a|: measured residual
    # <= 7.6e-16 of the sum of the terms' magnitudes -> 1e-13.
    rtol = 1e-13
    for _ in range(N_SYMBOLIC):
        p = _random_friction_parameters(rng)
        w1, w2 = _random_rates(rng, p.omega_c)
        x = (0.0, rng.uniform(-math.pi, math.pi), w1, w2)
        tau = rng.uniform(-3.0, 3.0)
        _, _, a1, a2 = fm.dynamics(x, tau, p)
        g_theta2, g_w1, g_w2 = _energy_gradient(x, p)
        terms = np.array([g_theta2 * w2, g_w1 * a1, g_w2 * a2])
        tau_a = min(max(tau, -p.tau_max), p.tau_max)
        want = (
            tau_a * w1
            - p.c1 * w1**2
            - p.c2 * w2**2
            - p.fc1 * w1 * math.tanh(w1 / p.omega_c)
            - p.fc2 * w2 * math.tanh(w2 / p.omega_c)
        )
        assert abs(terms.sum() - want) <= rtol * np.abs(terms).sum(), (x, tau, p)


# --------------------------------------------------------------------------
# 3. The torque limit
# --------------------------------------------------------------------------

LIMITED = PAPER.with_values(tau_max=0.15)


def _trajectory(tau, p, x0=(0.0, 3.0, 0.0, 0.5), steps=300):
    x, out = x0, []
    for _ in range(steps):
        x = fm.advance(x, tau, p, 0.01)
        out.append(x)
    return np.array(out)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_torque_beyond_the_limit_is_the_limit_bit_for_bit(sign):
    limit = _trajectory(sign * LIMITED.tau_max, LIMITED)
    for tau in (0.15000000000000002, 0.2, 5.0, 1e300, math.inf):
        assert_array_equal(_trajectory(sign * tau, LIMITED), limit)
    # ... and the limit binds: the unlimited plant with 5 N.m goes elsewhere.
    assert np.max(np.abs(_trajectory(sign * 5.0, PAPER) - limit)) > 1.0


def test_a_torque_within_the_limit_is_applied_as_it_is():
    assert_array_equal(_trajectory(0.1, LIMITED), _trajectory(0.1, PAPER))
    assert_array_equal(_trajectory(-0.15, LIMITED), _trajectory(-0.15, PAPER))


@pytest.mark.parametrize("tau", [0.0, -0.0, 1e-300, -3.5, 1e308, math.inf, -math.inf])
def test_without_a_limit_the_applied_torque_is_the_same_double(tau):
    got = fm.applied_torque(tau, PAPER)
    assert struct.pack("<d", got) == struct.pack("<d", tau)
    assert math.isnan(fm.applied_torque(math.nan, PAPER))
    assert math.isnan(fm.applied_torque(math.nan, LIMITED))  # NaN is not turned into a bound


# --------------------------------------------------------------------------
# 4. The defaults are the paper model, bit for bit
# --------------------------------------------------------------------------


def _paper_equations(theta2, w1, w2, p):
    """The paper model's equations in the order of operations before the friction existed."""
    s2, c2 = math.sin(theta2), math.cos(theta2)
    m2l2 = p.m2 * p.l2
    return (
        p.I1 + p.m2 * p.l1 * p.l1 + m2l2 * p.l2 * s2 * s2,
        m2l2 * p.l1 * c2,
        p.I2 + m2l2 * p.l2,
        -2.0 * m2l2 * p.l2 * s2 * c2 * w1 * w2 + m2l2 * p.l1 * s2 * w2 * w2 - p.c1 * w1,
        m2l2 * p.l2 * s2 * c2 * w1 * w1 + m2l2 * p.g * s2 - p.c2 * w2,
    )


def _bits(values):
    return [struct.pack("<d", v) for v in values]


def test_the_defaults_execute_the_paper_models_operations():
    """Signed zeros included: f - 0.0 * tanh(.) would turn a -0.0 force into +0.0."""
    rng = np.random.default_rng(SEED_BITS)
    undamped = PAPER.with_values(c1=0.0, c2=0.0)
    states = [(0.0, -0.0, -0.0, 0.0), (0.0, 0.0, 0.0, -0.0), (-0.0, -0.0, 0.0, 0.0)]
    states += [tuple(rng.uniform(-5.0, 5.0, size=4)) for _ in range(200)]
    negative_zero_seen = False
    for p in (PAPER, undamped):
        for x in states:
            want = _paper_equations(x[1], x[2], x[3], p)
            assert _bits(fm.equations_of_motion(x[1], x[2], x[3], p)) == _bits(want)
            negative_zero_seen |= any(v == 0.0 and math.copysign(1.0, v) < 0 for v in want)
    assert negative_zero_seen  # the signed-zero case is really among the states


# --------------------------------------------------------------------------
# 5. No true stiction: the creep of a joint under a torque below fc
# --------------------------------------------------------------------------

#: Base friction [N.m] and friction scale [rad/s] of the creep test; the pendulum's
#: own friction damps the swing that the base's start excites.
CREEP_PLANT = PAPER.with_values(c1=0.0, c2=0.0, fc1=0.005, fc2=0.001, omega_c=0.01)


def _creep_rate(tau):
    """omega1 after CREEP_DURATION of a constant tau, from rest, pendulum hanging."""
    x = (0.0, math.pi, 0.0, 0.0)
    for _ in range(round(CREEP_DURATION / CREEP_STEP)):
        x = fm.advance(x, tau, CREEP_PLANT, CREEP_STEP)
    return x


@pytest.mark.parametrize("ratio", [0.1, 0.5, 0.9])
def test_a_torque_below_the_friction_level_creeps_at_omega_c_atanh(ratio):
    """The docstring's statement: no sticking, a creep at omega_c atanh(tau/fc)."""
    tau = ratio * CREEP_PLANT.fc1
    x = _creep_rate(tau)
    assert_allclose(x[2], CREEP_PLANT.omega_c * math.atanh(ratio), rtol=CREEP_RTOL)
    # The hanging pendulum stays where it is (no centrifugal force at theta2 = pi).
    assert_allclose([x[1] - math.pi, x[3]], 0.0, atol=1e-9)
    if ratio == 0.1:  # for tau << fc the friction is a damper fc/omega_c
        assert_allclose(
            x[2], tau / (CREEP_PLANT.fc1 / CREEP_PLANT.omega_c), rtol=VISCOUS_READING_RTOL
        )


def test_a_torque_above_the_friction_level_slides_as_a_one_joint_model_does():
    """tau > fc: no steady rate without viscous damping, the base keeps speeding up.

    Oracle: the base alone, (I1 + m2 l1^2) w' = tau - fc1 tanh(w/omega_c) (the
    pendulum hanging rigidly from the arm), by solve_ivp.
    """
    from scipy.integrate import solve_ivp

    tau, duration = 1.2 * CREEP_PLANT.fc1, 5.0
    x = (0.0, math.pi, 0.0, 0.0)
    for _ in range(round(duration / CREEP_STEP)):
        x = fm.advance(x, tau, CREEP_PLANT, CREEP_STEP)
    p = CREEP_PLANT
    inertia = p.I1 + p.m2 * p.l1**2
    one_joint = solve_ivp(
        lambda _t, w: [(tau - p.fc1 * math.tanh(w[0] / p.omega_c)) / inertia],
        (0.0, duration),
        [0.0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
    )
    # The pendulum is not rigid: the base's acceleration tilts it by ~1e-3 rad and
    # its swing reacts on the base; measured deviation 0.23 % -> 1 %.
    assert_allclose(x[2], one_joint.y[0, -1], rtol=0.01)
    assert x[2] > 50 * p.omega_c * math.atanh(0.9)  # far beyond any creep rate
