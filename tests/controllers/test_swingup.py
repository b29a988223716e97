"""The swing-up controller (``controllers.swingup``): its energy law and its hand-over.

Oracles: the energy rate dE/dt = -(M12/M11) omega2 tau + ... derived by hand
in the module docstring, checked against the gradient of the controller's
energy along :func:`furuta_model.dynamics`; the true plant's energy at the
apexes of a swing (it must grow while pumping); the hand-over rules as the
docstring states them, driven by a recording stub.  The preset through the
master and the FMU: tests/cosim/test_swingup_preset.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import furuta_model as fm
from controllers import (Control, SlidingModeController, SwingUpController, SwingUpError,
                         SwingUpParameters, handles_full_circle, logged_columns, wrap_angle)
from controllers.swingup import BALANCE, SWING
from cosim.swingup import SWINGUP_PRESET

#: Seed of the random states of the energy-rate test.
SEED_RATE = 17
#: The preset's plant, whose model the hand-over tests use without error.
PLANT = SWINGUP_PRESET["plant"]


class RecordingCatch:
    """A balancing controller that records what it sees and returns a fixed output."""

    def __init__(self, output=10.0):
        self.seen, self.resets, self.output = [], 0, output

    def step(self, y):
        self.seen.append(tuple(y))
        return self.output

    def reset(self):
        self.resets += 1


def _controller(catch=None, **settings):
    return SwingUpController(PLANT.model_estimate(), catch or RecordingCatch(),
                             SwingUpParameters(**settings))


def _orbit_rate(controller, theta2, error=0.0):
    """omega2 [rad/s] approaching upright with E - E_up = ``error`` [J] (0: the orbit
    through upright), E the pendulum's energy with the arm free to recoil."""
    model = controller.model
    m11, m12, m22 = fm.mass_matrix(theta2, model)
    inertia = m22 - m12 * m12 / m11
    kinetic = model.m2 * model.g * model.l2 * (1.0 - math.cos(theta2)) + error
    return -math.copysign(math.sqrt(2.0 * kinetic / inertia), wrap_angle(theta2))


# --------------------------------------------------------------------------
# 1. The energy and its rate: why k > 0 pumps
# --------------------------------------------------------------------------

def test_the_torque_changes_the_swing_energy_at_the_stated_rate():
    """grad(E) . dynamics = -(M12/M11) w2 tau_a + p1^2 M11' w2 / (2 M11^2) - c2 w2^2
    - F2 w2 + (M12/M11) w2 (c1 w1 + F1), F the Coulomb torques (module docstring)."""
    p = PLANT.with_values(tau_max=math.inf, fc1=0.01, fc2=0.002)
    controller = SwingUpController(p, RecordingCatch())
    rng = np.random.default_rng(SEED_RATE)
    # Central differences of E: residual relative to the sum of the terms'
    # magnitudes measured 1.5e-7 at step 1e-4 (truncation, ~h^2), 2.2e-8 at 1e-5,
    # 1.0e-7 at 1e-6 (rounding, ~eps |E| / h): the difference's, not the
    # formula's (a term left out is O(1)) -> 1e-7 at 1e-5.
    step, rtol = 1e-5, 1e-7
    worst = 0.0
    for _ in range(200):
        x = np.array([0.0, rng.uniform(-math.pi, math.pi), *rng.uniform(-10.0, 10.0, 2)])
        tau = rng.uniform(-1.0, 1.0)
        xdot = np.array(fm.dynamics(tuple(x), tau, p))
        grad = [(sum(controller.swing_energy(tuple(x + e)))
                 - sum(controller.swing_energy(tuple(x - e)))) / (2 * step)
                for e in np.eye(4) * step]
        got = float(np.dot(grad, xdot))
        _, th2, w1, w2 = x
        m11, m12, _ = fm.mass_matrix(th2, p)
        dm11 = 2.0 * p.m2 * p.l2 ** 2 * math.sin(th2) * math.cos(th2)
        p1 = m11 * w1 + m12 * w2
        f1 = p.c1 * w1 + p.fc1 * math.tanh(w1 / p.omega_c)
        f2 = p.c2 * w2 + p.fc2 * math.tanh(w2 / p.omega_c)
        terms = [-(m12 / m11) * w2 * tau, p1 ** 2 * dm11 * w2 / (2 * m11 ** 2), -f2 * w2,
                 (m12 / m11) * w2 * f1]
        worst = max(worst, abs(got - sum(terms)) / sum(abs(t) for t in terms))
    assert worst <= rtol


def test_k_positive_pumps_the_pendulum_up_swing_after_swing():
    """From near hanging, the true plant's energy at each apex exceeds the last one's
    while it is far below E_up (no model error, exact sensor, no catch)."""
    model = PLANT.model_estimate()
    controller = SwingUpController(model, RecordingCatch(),
                                   SwingUpParameters(catch_angle=1e-9, release_angle=0.5))
    assert controller.params.k > 0.0
    x, apex_energy = (0.0, math.pi + 0.05, 0.0, 0.0), []
    for _ in range(300):                                  # 3 s
        nxt = fm.advance(x, controller.step(x).tau, PLANT, 0.01)
        if nxt[3] * x[3] < 0.0:
            apex_energy.append(sum(controller.swing_energy(nxt)))
        x = nxt
    e_up = controller.energy_up
    far = [e for e in apex_energy if e < e_up - 0.2 * (2 * e_up)]   # below 80 % of the way
    assert len(far) >= 4, apex_energy
    assert all(b > a for a, b in zip(far, far[1:])), far
    assert far[0] > -e_up        # the first half swing already pumped


def test_the_energy_up_is_that_of_upright_rest():
    controller = _controller()
    m = controller.model
    assert controller.energy_up == fm.energy((0.0, 0.0, 0.0, 0.0), m)
    assert_allclose(controller.energy_up, m.m2 * m.g * m.l2, rtol=1e-15)
    assert_allclose(sum(controller.swing_energy((3.0, 0.0, 2.5, 0.0))), controller.energy_up,
                    rtol=1e-15)   # the arm's spin alone is not the pendulum's energy


# --------------------------------------------------------------------------
# 2. The hand-over
# --------------------------------------------------------------------------

def test_it_catches_on_entering_the_catch_region_with_the_energy_right():
    catch = RecordingCatch(output=10.0)
    controller = _controller(catch)
    turns = 4.0 * math.pi                                 # theta2 is not wrapped for it
    outside = 0.3
    out = controller.step((1.0, outside + turns, 0.5, _orbit_rate(controller, outside)))
    assert out.mode == SWING and catch.seen == []
    inside = 0.15
    w2 = _orbit_rate(controller, inside)
    out = controller.step((1.0, inside + turns, 0.5, w2))
    assert out.mode == BALANCE and catch.resets == 1
    assert out.tau == PLANT.tau_max                       # 10 N.m asked, the limit applied
    assert_allclose(catch.seen[-1], (0.0, inside, 0.5, w2), atol=1e-14)
    assert abs(out.energy_error) < 1e-12                  # on the orbit through upright
    # The balancing controller sees theta1 relative to the catch and theta2 wrapped.
    controller.step((1.7, 0.1 + turns, 0.2, -0.5))
    assert_allclose(catch.seen[-1], (0.7, 0.1, 0.2, -0.5), atol=1e-14)
    # Beyond the release angle it swings again, within the limit.
    out = controller.step((1.7, 0.6 + turns, 0.2, 3.0))
    assert out.mode == SWING and abs(out.tau) <= PLANT.tau_max and len(catch.seen) == 2


@pytest.mark.parametrize("case", ["energy", "arm rate", "already inside"])
def test_it_does_not_catch_what_it_could_not_hold(case):
    controller = _controller()
    p = controller.params
    inside = 0.15
    w1, w2 = 0.5, _orbit_rate(controller, inside)
    if case == "energy":            # too fast: E - E_up beyond the tolerance
        w2 = _orbit_rate(controller, inside, 1.01 * p.energy_tolerance)
    elif case == "arm rate":
        w1 = 1.1 * p.catch_rate
    else:                           # inside already at the previous step, with the wrong energy
        controller.step((0.0, inside + 0.01, 0.5,
                         _orbit_rate(controller, inside + 0.01, 2.0 * p.energy_tolerance)))
    before = (0.0, 0.3, w1, _orbit_rate(controller, 0.3)) if case != "already inside" else None
    if before:
        controller.step(before)
    out = controller.step((0.0, inside, w1, w2))
    assert out.mode == SWING


def test_just_within_the_energy_tolerance_it_catches():
    """The counterpart of the case "energy" above: the tolerance is the boundary."""
    controller = _controller()
    tolerance = controller.params.energy_tolerance
    controller.step((0.0, 0.3, 0.5, _orbit_rate(controller, 0.3)))
    out = controller.step((0.0, 0.15, 0.5, _orbit_rate(controller, 0.15, 0.99 * tolerance)))
    assert out.mode == BALANCE
    assert_allclose(out.energy_error, 0.99 * tolerance, rtol=1e-9)


def test_the_balancing_controllers_torque_is_applied_within_the_limit():
    controller = _controller(RecordingCatch(Control(0.1)))
    out = controller.step((0.0, 0.01, 0.0, 0.0))   # at rest near upright: caught at once
    assert out.mode == BALANCE and out.tau == 0.1
    out = _controller(RecordingCatch(-7.0)).step((0.0, 0.01, 0.0, 0.0))
    assert out.tau == -PLANT.tau_max


@pytest.mark.parametrize("angle, wrapped", [(0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi),
                                            (3 * math.pi, math.pi), (2 * math.pi + 0.1, 0.1),
                                            (-2 * math.pi - 0.1, -0.1), (7.0, 7.0 - 2 * math.pi)])
def test_wrap_angle_is_to_minus_pi_exclusive_pi_inclusive(angle, wrapped):
    assert_allclose(wrap_angle(angle), wrapped, atol=1e-15)
    assert -math.pi < wrap_angle(angle) <= math.pi


def test_it_declares_the_full_circle_and_its_columns():
    assert SwingUpController.full_circle is True and handles_full_circle(SwingUpController)
    assert not handles_full_circle(SlidingModeController)   # the paper's keep the rule
    names = [c.name for c in logged_columns(SwingUpController)]
    assert names == ["energy_error", "mode", "kinetic_scale"]
    out = _controller().step((0.0, math.pi, 0.0, 0.0))
    assert all(hasattr(out, n) for n in names)


# --------------------------------------------------------------------------
# 3. Settings and construction
# --------------------------------------------------------------------------

@pytest.mark.parametrize("settings, needle", [
    ({"k": 0.0}, "k must be > 0 [N.m/J]"), ({"k": -1.0}, "k must be > 0"),
    ({"catch_angle": math.nan}, "catch_angle must be a finite number [rad]"),
    ({"energy_tolerance": 0.0}, "energy_tolerance must be > 0 [J]"),
    ({"momentum_gain": -0.1}, "momentum_gain must be >= 0 [1/s]"),
    ({"gamma": True}, "gamma must be a finite number"),
    ({"release_angle": 3.5}, "release_angle must be <= pi"),
    ({"catch_angle": 0.6, "release_angle": 0.5}, "catch_angle (0.6 rad) must be below "
                                                 "release_angle (0.5 rad)"),
    ({"catch": "foo"}, "catch must be one of lqr, smc-ann, smc-sat, got 'foo'"),
])
def test_bad_settings_are_refused_by_name(settings, needle):
    with pytest.raises(SwingUpError) as info:
        SwingUpParameters(**settings)
    assert needle in str(info.value)


def test_gains_that_may_be_off_take_zero():
    p = SwingUpParameters(momentum_gain=0.0, base_stiffness=0.0, gamma=0.0)
    assert (p.momentum_gain, p.base_stiffness, p.gamma) == (0.0, 0.0, 0.0)


def test_construction_needs_a_catch_controller():
    with pytest.raises(SwingUpError, match="step"):
        SwingUpController(PLANT, object())
    with pytest.raises(SwingUpError, match="balancing controller"):
        SwingUpController.from_scenario(None)


def test_from_scenario_takes_the_scenarios_model_and_set_point():
    from cosim.config import make_scenario

    scenario = make_scenario("demo", theta1_ref=0.3, plant={"tau_max": 0.3})
    controller = SwingUpController.from_scenario(scenario, catch=RecordingCatch())
    assert controller.model == scenario.controller_model()
    assert controller.model.tau_max == 0.3 and controller.theta1_ref == 0.3
