"""The swing-up controller (``controllers.swingup``), and its preset through the master and the FMU.

The controller: its energy law and its hand-over.  Oracles: the energy rate
dE/dt = -(M12/M11) omega2 tau + ... derived by hand in the module docstring,
checked against the gradient of the controller's energy along
:func:`furuta_model.dynamics`; the true plant's energy at the apexes of a
swing (it must grow while pumping); the hand-over rules as the docstring
states them, driven by a recording stub.

The preset through the master and the FMU, and the master's full-circle rule.
Oracles: the issue's criterion computed here with numpy's own wrapping
(|theta2 mod 2 pi| < 0.02 rad over the last 2 s of 15 s), independent of the
project's ``wrap_angle`` and ``success``; the torque limit of the plant; the
master's rule read from the protocol (a full-circle controller is not
stopped at |theta2| > pi/2, the paper's controllers are).
"""

from __future__ import annotations

import math

import furuta_model as fm
import numpy as np
import pytest
from numpy.testing import assert_allclose

import cosim
from controllers import (
    Control,
    SlidingModeController,
    SwingUpController,
    SwingUpError,
    SwingUpParameters,
    handles_full_circle,
    logged_columns,
    wrap_angle,
)
from controllers.swingup import BALANCE, SWING
from cosim import cli
from cosim.config import SWINGUP_PRESET, make_scenario
from cosim.studies.swingup_study import SUCCESS_ANGLE, SUCCESS_HOLD, catch_time, success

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
    return SwingUpController(
        PLANT.model_estimate(), catch or RecordingCatch(), SwingUpParameters(**settings)
    )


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
        grad = [
            (
                sum(controller.swing_energy(tuple(x + e)))
                - sum(controller.swing_energy(tuple(x - e)))
            )
            / (2 * step)
            for e in np.eye(4) * step
        ]
        got = float(np.dot(grad, xdot))
        _, th2, w1, w2 = x
        m11, m12, _ = fm.mass_matrix(th2, p)
        dm11 = 2.0 * p.m2 * p.l2**2 * math.sin(th2) * math.cos(th2)
        p1 = m11 * w1 + m12 * w2
        f1 = p.c1 * w1 + p.fc1 * math.tanh(w1 / p.omega_c)
        f2 = p.c2 * w2 + p.fc2 * math.tanh(w2 / p.omega_c)
        terms = [
            -(m12 / m11) * w2 * tau,
            p1**2 * dm11 * w2 / (2 * m11**2),
            -f2 * w2,
            (m12 / m11) * w2 * f1,
        ]
        worst = max(worst, abs(got - sum(terms)) / sum(abs(t) for t in terms))
    assert worst <= rtol


def test_k_positive_pumps_the_pendulum_up_swing_after_swing():
    """From near hanging, the true plant's energy at each apex exceeds the last one's
    while it is far below E_up (no model error, exact sensor, no catch)."""
    model = PLANT.model_estimate()
    controller = SwingUpController(
        model, RecordingCatch(), SwingUpParameters(catch_angle=1e-9, release_angle=0.5)
    )
    assert controller.params.k > 0.0
    x, apex_energy = (0.0, math.pi + 0.05, 0.0, 0.0), []
    for _ in range(300):  # 3 s
        nxt = fm.advance(x, controller.step(x).tau, PLANT, 0.01)
        if nxt[3] * x[3] < 0.0:
            apex_energy.append(sum(controller.swing_energy(nxt)))
        x = nxt
    e_up = controller.energy_up
    far = [e for e in apex_energy if e < e_up - 0.2 * (2 * e_up)]  # below 80 % of the way
    assert len(far) >= 4, apex_energy
    assert all(b > a for a, b in zip(far, far[1:])), far
    assert far[0] > -e_up  # the first half swing already pumped


def test_the_energy_up_is_that_of_upright_rest():
    controller = _controller()
    m = controller.model
    assert controller.energy_up == fm.energy((0.0, 0.0, 0.0, 0.0), m)
    assert_allclose(controller.energy_up, m.m2 * m.g * m.l2, rtol=1e-15)
    assert_allclose(
        sum(controller.swing_energy((3.0, 0.0, 2.5, 0.0))), controller.energy_up, rtol=1e-15
    )  # the arm's spin alone is not the pendulum's energy


# --------------------------------------------------------------------------
# 2. The hand-over
# --------------------------------------------------------------------------


def test_it_catches_on_entering_the_catch_region_with_the_energy_right():
    catch = RecordingCatch(output=10.0)
    controller = _controller(catch)
    turns = 4.0 * math.pi  # theta2 is not wrapped for it
    outside = 0.3
    out = controller.step((1.0, outside + turns, 0.5, _orbit_rate(controller, outside)))
    assert out.mode == SWING and catch.seen == []
    inside = 0.15
    w2 = _orbit_rate(controller, inside)
    out = controller.step((1.0, inside + turns, 0.5, w2))
    assert out.mode == BALANCE and catch.resets == 1
    assert out.tau == PLANT.tau_max  # 10 N.m asked, the limit applied
    assert_allclose(catch.seen[-1], (0.0, inside, 0.5, w2), atol=1e-14)
    assert abs(out.energy_error) < 1e-12  # on the orbit through upright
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
    if case == "energy":  # too fast: E - E_up beyond the tolerance
        w2 = _orbit_rate(controller, inside, 1.01 * p.energy_tolerance)
    elif case == "arm rate":
        w1 = 1.1 * p.catch_rate
    else:  # inside already at the previous step, with the wrong energy
        controller.step(
            (
                0.0,
                inside + 0.01,
                0.5,
                _orbit_rate(controller, inside + 0.01, 2.0 * p.energy_tolerance),
            )
        )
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
    out = controller.step((0.0, 0.01, 0.0, 0.0))  # at rest near upright: caught at once
    assert out.mode == BALANCE and out.tau == 0.1
    out = _controller(RecordingCatch(-7.0)).step((0.0, 0.01, 0.0, 0.0))
    assert out.tau == -PLANT.tau_max


@pytest.mark.parametrize(
    "angle, wrapped",
    [
        (0.0, 0.0),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3 * math.pi, math.pi),
        (2 * math.pi + 0.1, 0.1),
        (-2 * math.pi - 0.1, -0.1),
        (7.0, 7.0 - 2 * math.pi),
    ],
)
def test_wrap_angle_is_to_minus_pi_exclusive_pi_inclusive(angle, wrapped):
    assert_allclose(wrap_angle(angle), wrapped, atol=1e-15)
    assert -math.pi < wrap_angle(angle) <= math.pi


def test_it_declares_the_full_circle_and_its_columns():
    assert SwingUpController.full_circle is True and handles_full_circle(SwingUpController)
    assert not handles_full_circle(SlidingModeController)  # the paper's keep the rule
    names = [c.name for c in logged_columns(SwingUpController)]
    assert names == ["energy_error", "mode", "kinetic_scale"]
    out = _controller().step((0.0, math.pi, 0.0, 0.0))
    assert all(hasattr(out, n) for n in names)


# --------------------------------------------------------------------------
# 3. Settings and construction
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "settings, needle",
    [
        ({"k": 0.0}, "k must be > 0 [N.m/J]"),
        ({"k": -1.0}, "k must be > 0"),
        ({"catch_angle": math.nan}, "catch_angle must be a finite number [rad]"),
        ({"energy_tolerance": 0.0}, "energy_tolerance must be > 0 [J]"),
        ({"momentum_gain": -0.1}, "momentum_gain must be >= 0 [1/s]"),
        ({"gamma": True}, "gamma must be a finite number"),
        ({"release_angle": 3.5}, "release_angle must be <= pi"),
        (
            {"catch_angle": 0.6, "release_angle": 0.5},
            "catch_angle (0.6 rad) must be below release_angle (0.5 rad)",
        ),
        ({"catch": "foo"}, "catch must be one of lqr, smc-ann, smc-sat, got 'foo'"),
    ],
)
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


def test_from_scenario_builds_the_catch_its_settings_name():
    """Without a catch given, the one of ``catch``: the LQR of the weights its docstring
    states (Q = diag(0.003, 1, 0.001, 0.025), R = 40), or an SMC variant of the demo gains."""
    from furuta_model import paper

    from controllers import LqrController, LqrWeights, SlidingModeController, design_gain
    from cosim.config import make_scenario

    scenario = make_scenario("swingup")
    model = scenario.controller_model()
    lqr = SwingUpController.from_scenario(scenario).catch
    weights = LqrWeights(q_theta1=0.003, q_theta2=1.0, q_omega1=0.001, q_omega2=0.025, r=40.0)
    assert isinstance(lqr, LqrController) and lqr.theta1_ref == 0.0
    assert lqr.gain == design_gain(model, scenario.step, weights)
    smc = SwingUpController.from_scenario(scenario, SwingUpParameters(catch="smc-sat")).catch
    assert isinstance(smc, SlidingModeController) and smc.variant.value == "smc-sat"
    assert smc.dt == scenario.step
    assert {n: getattr(smc.gains, n) for n in paper.DEMO_GAINS} == paper.DEMO_GAINS


def test_from_scenario_takes_the_scenarios_model_and_set_point():
    from cosim.config import make_scenario

    scenario = make_scenario("demo", theta1_ref=0.3, plant={"tau_max": 0.3})
    controller = SwingUpController.from_scenario(scenario, catch=RecordingCatch())
    assert controller.model == scenario.controller_model()
    assert controller.model.tau_max == 0.3 and controller.theta1_ref == 0.3


def test_from_scenario_takes_the_default_or_the_given_settings_and_builds_its_catch():
    from dataclasses import replace

    from controllers import LqrController
    from controllers.swingup import CATCH_GAINS
    from cosim.config import make_scenario

    scenario = make_scenario("demo")
    default = SwingUpController.from_scenario(scenario, catch=RecordingCatch())
    assert default.params == SwingUpParameters()
    given = replace(SwingUpParameters(), k=7.0)
    assert SwingUpController.from_scenario(scenario, given, catch=RecordingCatch()).params is given
    # no catch given: the one params.catch names, for the scenario's model and step
    lqr = SwingUpController.from_scenario(scenario).catch
    assert isinstance(lqr, LqrController)
    sat = SwingUpController.from_scenario(scenario, replace(given, catch="smc-sat")).catch
    assert isinstance(sat, SlidingModeController)
    assert (sat.model, sat.gains, sat.dt) == (
        scenario.controller_model(),
        CATCH_GAINS,
        scenario.step,
    )


def test_a_setting_field_carries_its_default_unit_description_and_rule():
    """The settings' field helper, called anew (the dataclass calls it at import only)."""
    from controllers.swingup import _setting

    f = _setting(2.0, "N.m/J", "a gain")
    assert f.default == 2.0
    assert dict(f.metadata) == {"unit": "N.m/J", "description": "a gain", "rule": "positive"}
    assert _setting(0.0, "1", "off", rule="nonnegative").metadata["rule"] == "nonnegative"


# -- the preset through the master and the FMU -------------------------------------------

#: The issue's criterion: within 0.02 rad of upright over the last 2 s of 15 s.
ANGLE, HOLD, T_END = 0.02, 2.0, 15.0
#: A logged time is k h in floating point, a few ulp off the grid [s].
TIME_SLACK = 1e-9
#: Seed of the noisy run.
NOISE_SEED = 3


def _held_upright(columns) -> bool:
    t, theta2 = np.asarray(columns["time"]), np.asarray(columns["theta2"])
    wrapped = np.mod(theta2 + math.pi, 2 * math.pi) - math.pi
    last = t >= t[-1] - HOLD - TIME_SLACK
    return bool(t[-1] == T_END and np.all(np.abs(wrapped[last]) < ANGLE))


def test_the_preset_is_the_issues_rig():
    s = make_scenario("swingup")
    assert s.controller == "swingup" and s.params.catch == "lqr"
    assert tuple(s.initial_state) == (0.0, math.pi, 0.0, 0.0)
    assert (s.plant.tau_max, s.plant.fc1, s.plant.fc2) == (0.3, 0.005, 0.0002)
    assert s.sensor.encoder_counts == 2048 and s.param_error == 0.15 and s.t_end == T_END
    assert (SUCCESS_ANGLE, SUCCESS_HOLD) == (ANGLE, HOLD)


def test_through_the_fmu_the_preset_swings_up_and_balances(plant_fmu):
    result = cosim.simulate(make_scenario("swingup"), plant_fmu)
    columns = result.columns()
    assert not result.diverged
    assert _held_upright(columns)
    assert success(columns)  # the project's criterion agrees
    # it started hanging and swung: theta2 went through the horizontal
    assert abs(columns["theta2"][0]) == math.pi and np.min(np.abs(columns["theta2"])) < 0.5
    assert np.max(np.abs(columns["tau"])) <= 0.3  # the torque limit
    assert 0.0 < catch_time(columns) < T_END - HOLD
    assert result.names[-2:] == ("theta1_meas", "theta2_meas")


def test_without_learning_the_model_error_leaves_it_short():
    """gamma = 0 (no kinetic scale learnt): the +15 % error keeps it from upright;
    so the preset's success is the controller's, not the plant's."""
    result = cosim.simulate(
        make_scenario("swingup", controller_params={"gamma": 0.0}), backend="python"
    )
    assert not _held_upright(result.columns()) and math.isnan(catch_time(result.columns()))


def test_with_a_count_of_noise_it_still_succeeds_and_the_seed_fixes_the_run():
    q = 2 * math.pi / 2048
    scenario = make_scenario("swingup", noise_std=q, noise_seed=NOISE_SEED)
    first = cosim.simulate(scenario, backend="python")
    assert first.rows == cosim.simulate(scenario, backend="python").rows
    assert _held_upright(first.columns())


@pytest.mark.parametrize("catch", ["lqr", "smc-ann", "smc-sat"])
def test_each_catch_takes_over_near_upright(catch):
    """From just off upright the swing-up hands over at once, to the catch named."""
    scenario = make_scenario(
        "swingup", theta2_0=0.05, t_end=1.0, controller_params={"catch": catch}
    )
    result = cosim.simulate(scenario, backend="python")
    assert result.columns()["mode"][0] == 1.0 and not result.diverged


def test_the_master_does_not_stop_a_full_circle_controller_below_the_horizontal():
    result = cosim.simulate(make_scenario("swingup", t_end=1.0), backend="python")
    assert not result.diverged and abs(result.columns()["theta2"][0]) > math.pi / 2


def test_the_paper_controllers_keep_the_horizontal_rule():
    result = cosim.simulate(
        make_scenario("swingup", controller="smc-ann", t_end=1.0), backend="python"
    )
    assert result.diverged_at == 0.0 and "pi/2" in result.reason


class TruthyFullCircle:
    """A plug-in that claims the full circle with 1, not True: the rule stays."""

    full_circle = 1

    def __init__(self, scenario, params):
        pass

    def step(self, y):
        return 0.0


def test_only_true_lifts_the_rule_for_a_plug_in():
    result = cosim.simulate(
        make_scenario("swingup", controller=f"{__name__}:TruthyFullCircle", t_end=0.1),
        backend="python",
    )
    assert result.diverged_at == 0.0


def test_run_preset_swingup_writes_its_csv(tmp_path, plant_fmu):
    out = tmp_path / "swingup.csv"
    assert (
        cli.main(
            ["run", "--preset", "swingup", "--catch", "lqr", "--t-end", "1", "--out", str(out)]
        )
        == cli.EXIT_OK
    )
    header = out.read_text().splitlines()[0]
    assert header == (
        '"time","theta1","theta2","omega1","omega2","tau","energy_error",'
        '"mode","kinetic_scale","theta1_meas","theta2_meas"'
    )


def test_catch_on_another_controller_is_one_line_and_exit_status_2(tmp_path, capsys):
    assert (
        cli.main(
            ["run", "--controller", "smc-ann", "--catch", "lqr", "--out", str(tmp_path / "x.csv")]
        )
        == cli.EXIT_USAGE
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "catch" in err


#: The push: the full torque over these steps from t = 8 s, after the catch at ~4 s.
PUSH_START, PUSH_STEPS = 800, 30


class PushedSwingUp(SwingUpController):
    """The preset's swing-up, overridden by +tau_max for 0.3 s from t = 8 s: a push
    that the balancing controller cannot hold."""

    def reset(self):
        super().reset()
        self.k = 0

    def step(self, y):
        out = super().step(y)
        self.k += 1
        if PUSH_START < self.k <= PUSH_START + PUSH_STEPS:
            return out._replace(tau=0.3)
        return out


def test_a_pendulum_pushed_off_is_swung_up_and_caught_again():
    scenario = make_scenario("swingup", controller=f"{__name__}:PushedSwingUp", t_end=20.0)
    columns = cosim.simulate(scenario, backend="python").columns()
    mode, t = columns["mode"], columns["time"]
    assert mode[PUSH_START] == 1.0  # balancing when pushed
    released = np.flatnonzero((t > 8.0) & (mode == 0.0))
    assert len(released)  # it lost the pendulum, swung
    assert mode[-1] == 1.0 and np.sum(np.diff(mode) > 0) == 2  # caught twice in all
    theta2 = np.mod(columns["theta2"] + math.pi, 2 * math.pi) - math.pi
    assert np.all(np.abs(theta2[t >= 18.0 - TIME_SLACK]) < ANGLE)


# --------------------------------------------------------------------------
# The learning of the kinetic scale rho, its hand-over boundaries and its torque,
# each against the module docstring's formula written out here
# --------------------------------------------------------------------------

#: gamma of the learning tests: small enough that no factor reaches its bound.
GAMMA = 0.3


def _weight(controller):
    m = controller.model
    return m.m2 * m.g * m.l2


def _learning(controller, previous, now, theta2=None, kinetic=0.0):
    """_learn after a swing step at ``previous`` = (wrapped theta2, omega2), at ``now``."""
    controller._previous = previous
    wrapped, w2 = now
    controller._learn(wrapped, w2, wrapped if theta2 is None else theta2, kinetic)
    return controller.kinetic_scale


def test_an_apex_short_of_upright_after_braking_shrinks_rho_by_the_shortfall():
    controller = _controller(gamma=GAMMA)
    controller._braked = True
    theta2 = 0.4  # the apex, 0.4 rad short of upright, in the upper half
    rho = _learning(controller, (0.41, 0.2), (theta2, -0.1), theta2 + 4.0 * math.pi)
    # 1 - gamma * m2 g l2 (1 - cos theta2) / (2 m2 g l2)
    assert rho == pytest.approx(1.0 - GAMMA * (1.0 - math.cos(theta2)) / 2.0, rel=1e-12)
    assert controller._braked is False  # a new half swing starts


def test_an_apex_without_braking_or_in_the_lower_half_leaves_rho():
    fresh = _controller(gamma=GAMMA)  # nothing braked yet at the start of a run
    assert _learning(fresh, (0.41, 0.2), (0.4, -0.1)) == 1.0
    braked = _controller(gamma=GAMMA)
    braked._braked = True
    assert _learning(braked, (2.0, 0.2), (1.9, -0.1)) == 1.0  # below the horizontal
    braked._braked = True
    assert _learning(braked, (1.6, 0.2), (1.5, -0.1)) == 1.0  # the previous one below it
    # at exactly the horizontal it is not the upper half
    braked._braked = True
    assert _learning(braked, (0.5 * math.pi, 0.2), (1.5, -0.1)) == 1.0
    braked._braked = True
    assert _learning(braked, (1.5, 0.2), (0.5 * math.pi, -0.1)) == 1.0


def test_a_pass_over_the_top_grows_rho_by_its_kinetic_energy():
    controller = _controller(gamma=GAMMA)
    controller.kinetic_scale = 1.1
    kinetic = 0.002  # J, the model's kinetic energy at the top
    rho = _learning(controller, (0.05, -2.0), (-0.05, -2.0), kinetic=kinetic)
    excess = 1.1 * kinetic
    assert rho == pytest.approx(1.1 * (1.0 + GAMMA * excess / (2.0 * _weight(controller))), 1e-12)
    # the same rates without a change of side, or with one below the horizontal: no change
    assert _learning(controller, (0.06, -2.0), (0.05, -2.0), kinetic=kinetic) == rho
    assert _learning(controller, (3.1, -2.0), (-3.1, -2.0), kinetic=kinetic) == rho
    # from exactly upright to one side is no change of side
    assert _learning(controller, (0.0, -2.0), (-0.05, -2.0), kinetic=kinetic) == rho
    # a previous rate of exactly zero makes no apex: the change of side is a crossing
    grown = _learning(controller, (0.05, 0.0), (-0.05, -2.0), kinetic=kinetic)
    assert grown == pytest.approx(rho * (1.0 + GAMMA * rho * kinetic / (2.0 * _weight(controller))))


def test_one_update_and_rho_stay_within_their_bounds():
    controller = _controller(gamma=100.0)
    controller._braked = True
    assert _learning(controller, (1.2, 0.2), (1.1, -0.1)) == pytest.approx(0.8)  # one step
    controller.kinetic_scale = 0.55
    controller._braked = True
    assert _learning(controller, (1.2, 0.2), (1.1, -0.1)) == 0.5  # rho's lower bound
    controller.kinetic_scale = 1.9
    assert _learning(controller, (0.1, -2.0), (-0.1, -2.0), kinetic=1.0) == 2.0
    controller.kinetic_scale = 1.0
    assert _learning(controller, (0.1, -2.0), (-0.1, -2.0), kinetic=1.0) == 1.25


def test_the_swing_torque_is_the_documented_law():
    """u = sat(sat(k (E_rho - E_up) sgn(omega2 cos theta2)) - k_p p1 - k_theta (theta1 -
    theta1_ref)), with sgn(0) = +1, the outputs naming E - E_up, SWING and rho."""
    params = SwingUpParameters(k=0.05, momentum_gain=0.01, base_stiffness=0.02)
    model = PLANT.model_estimate()
    for y, ref, rho in [
        ((0.3, 2.5, 0.1, 0.4), 0.7, 1.0),  # omega2 cos theta2 in (-1, 0)
        ((0.3, 2.5, 0.1, -0.4), -0.2, 1.3),  # in (0, 1)
        ((-1.0, 3.0, 0.0, 0.0), 0.5, 0.9),  # zero: a kick of sign +1
    ]:
        controller = SwingUpController(model, RecordingCatch(), params, theta1_ref=ref)
        controller.kinetic_scale = rho
        kinetic, potential = controller.swing_energy(y)
        pumping = rho * kinetic + potential - controller.energy_up
        sign = 1.0 if y[3] * math.cos(y[1]) >= 0.0 else -1.0
        m11, m12, _ = fm.mass_matrix(y[1], model)
        p1 = m11 * y[2] + m12 * y[3]
        pump = max(-model.tau_max, min(model.tau_max, params.k * pumping * sign))
        assert abs(params.k * pumping) < model.tau_max  # the pumping term is not clipped
        expected = pump - params.momentum_gain * p1 - params.base_stiffness * (y[0] - ref)
        out = controller.step(y)
        assert abs(expected) < model.tau_max
        assert out.tau == pytest.approx(expected, rel=1e-12, abs=1e-15)
        assert out.mode == SWING and out.kinetic_scale == rho
        assert out.energy_error == pytest.approx(kinetic + potential - controller.energy_up)


def _catch_state(controller, inside=0.15):
    return (
        0.0,
        inside,
        0.5,
        _orbit_rate(controller, inside, 0.5 * controller.params.energy_tolerance),
    )


def test_the_hand_over_boundaries_are_strict():
    """Enter below catch_angle, with |E - E_up| below the tolerance and |omega1| below
    catch_rate: a value equal to its bound does not catch; the previous sample at the
    catch angle is still outside."""
    probe = _controller()
    y = _catch_state(probe)
    error = abs(probe.step(y).energy_error)
    outside = (0.0, 0.3, 0.5, _orbit_rate(probe, 0.3))
    for settings in (
        {"catch_angle": y[1]},
        {"energy_tolerance": error},
        {"catch_rate": abs(y[2])},
    ):
        controller = _controller(**settings)
        controller.step(outside)
        assert controller.step(y).mode == SWING, settings
    controller = _controller(catch_angle=0.2)
    controller.step((0.0, 0.2, 0.5, _orbit_rate(controller, 0.2)))  # on the boundary
    assert controller.step(y).mode == BALANCE


def test_it_releases_beyond_the_release_angle_only():
    controller = _controller(release_angle=0.5)
    controller.step((0.0, 0.3, 0.5, _orbit_rate(controller, 0.3)))
    assert controller.step(_catch_state(controller)).mode == BALANCE
    assert controller.step((0.0, 0.5, 0.0, 1.0)).mode == BALANCE  # at the angle: held
    controller._braked = True
    out = controller.step((0.0, 0.50001, 0.0, 1.0))
    assert out.mode == SWING and controller._previous == (0.50001, 1.0)
    assert out.kinetic_scale == 1.0


def test_a_braked_half_swing_is_forgotten_at_a_release():
    """After a release the next apex is not judged on the braking before the catch."""
    controller = _controller(gamma=GAMMA, release_angle=0.5)
    controller.step((0.0, 0.3, 0.5, _orbit_rate(controller, 0.3)))
    controller.step(_catch_state(controller))
    controller._braked = True
    controller.step((0.0, 0.6, 0.0, 0.001))  # released, little energy: no braking
    controller.step((0.0, 0.61, 0.0, -0.001))  # an apex in the upper half
    assert controller.kinetic_scale == 1.0


def test_the_output_of_a_balancing_step_carries_the_error_and_rho():
    controller = _controller(RecordingCatch(0.01))
    controller.kinetic_scale = 1.2
    out = controller.step((0.0, 0.01, 0.0, 0.0))
    assert out.mode == BALANCE and out.kinetic_scale == 1.2
    assert out.energy_error == pytest.approx(
        sum(controller.swing_energy((0.0, 0.01, 0.0, 0.0))) - controller.energy_up
    )


@pytest.mark.parametrize("bad", [True, "0", math.nan, math.inf])
def test_the_base_set_point_must_be_a_finite_number(bad):
    with pytest.raises(SwingUpError) as info:
        SwingUpController(PLANT.model_estimate(), RecordingCatch(), theta1_ref=bad)
    assert str(info.value) == f"theta1_ref must be a finite number [rad], got {bad!r}"


def test_the_base_set_point_defaults_to_zero():
    assert SwingUpController(PLANT.model_estimate(), RecordingCatch()).theta1_ref == 0.0


def test_the_release_angle_may_be_pi_and_the_catch_angle_must_be_below_it():
    assert SwingUpParameters(release_angle=math.pi).release_angle == math.pi
    with pytest.raises(SwingUpError, match="release_angle must be <= pi"):
        SwingUpParameters(release_angle=math.nextafter(math.pi, 4.0))
    with pytest.raises(SwingUpError, match=r"catch_angle \(0.5 rad\) must be below release_angle"):
        SwingUpParameters(catch_angle=0.5, release_angle=0.5)


def test_an_smc_catch_samples_at_the_step_given():
    from controllers.swingup import CATCH_GAINS, build_catch

    catch = build_catch("smc-ann", PLANT.model_estimate(), 0.005)
    assert catch.dt == 0.005 and catch.gains == CATCH_GAINS
