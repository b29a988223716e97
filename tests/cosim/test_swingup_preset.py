"""The swing-up preset through the master and the FMU, and the master's full-circle rule.

Oracles: the issue's criterion computed here with numpy's own wrapping
(|theta2 mod 2 pi| < 0.02 rad over the last 2 s of 15 s), independent of the
project's ``wrap_angle`` and ``success``; the torque limit of the plant; the
master's rule read from the protocol (a full-circle controller is not
stopped at |theta2| > pi/2, the paper's controllers are).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cosim
from cosim import cli
from cosim.config import make_scenario
from cosim.swingup import SUCCESS_ANGLE, SUCCESS_HOLD, SwingUp, catch_time, success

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
    assert success(columns)                               # the project's criterion agrees
    # it started hanging and swung: theta2 went through the horizontal
    assert abs(columns["theta2"][0]) == math.pi and np.min(np.abs(columns["theta2"])) < 0.5
    assert np.max(np.abs(columns["tau"])) <= 0.3          # the torque limit
    assert 0.0 < catch_time(columns) < T_END - HOLD
    assert result.names[-2:] == ("theta1_meas", "theta2_meas")


def test_without_learning_the_model_error_leaves_it_short():
    """gamma = 0 (no kinetic scale learnt): the +15 % error keeps it from upright;
    so the preset's success is the controller's, not the plant's."""
    result = cosim.simulate(make_scenario("swingup", controller_params={"gamma": 0.0}),
                            backend="python")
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
    scenario = make_scenario("swingup", theta2_0=0.05, t_end=1.0,
                             controller_params={"catch": catch})
    result = cosim.simulate(scenario, backend="python")
    assert result.columns()["mode"][0] == 1.0 and not result.diverged


def test_the_master_does_not_stop_a_full_circle_controller_below_the_horizontal():
    result = cosim.simulate(make_scenario("swingup", t_end=1.0), backend="python")
    assert not result.diverged and abs(result.columns()["theta2"][0]) > math.pi / 2


def test_the_paper_controllers_keep_the_horizontal_rule():
    result = cosim.simulate(make_scenario("swingup", controller="smc-ann", t_end=1.0),
                            backend="python")
    assert result.diverged_at == 0.0 and "pi/2" in result.reason


class TruthyFullCircle:
    """A plug-in that claims the full circle with 1, not True: the rule stays."""

    full_circle = 1

    def __init__(self, scenario, params):
        pass

    def step(self, y):
        return 0.0


def test_only_true_lifts_the_rule_for_a_plug_in():
    result = cosim.simulate(make_scenario("swingup", controller=f"{__name__}:TruthyFullCircle",
                                          t_end=0.1), backend="python")
    assert result.diverged_at == 0.0


def test_run_preset_swingup_writes_its_csv(tmp_path, plant_fmu):
    out = tmp_path / "swingup.csv"
    assert cli.main(["run", "--preset", "swingup", "--catch", "lqr", "--t-end", "1",
                     "--out", str(out)]) == cli.EXIT_OK
    header = out.read_text().splitlines()[0]
    assert header == ('"time","theta1","theta2","omega1","omega2","tau","energy_error",'
                      '"mode","kinetic_scale","theta1_meas","theta2_meas"')


def test_catch_on_another_controller_is_one_line_and_exit_status_2(tmp_path, capsys):
    assert cli.main(["run", "--controller", "smc-ann", "--catch", "lqr",
                     "--out", str(tmp_path / "x.csv")]) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "catch" in err


#: The push: the full torque over these steps from t = 8 s, after the catch at ~4 s.
PUSH_START, PUSH_STEPS = 800, 30


class PushedSwingUp(SwingUp):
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
    assert mode[PUSH_START] == 1.0                     # balancing when pushed
    released = np.flatnonzero((t > 8.0) & (mode == 0.0))
    assert len(released)                                       # it lost the pendulum, swung
    assert mode[-1] == 1.0 and np.sum(np.diff(mode) > 0) == 2  # caught twice in all
    theta2 = np.mod(columns["theta2"] + math.pi, 2 * math.pi) - math.pi
    assert np.all(np.abs(theta2[t >= 18.0 - TIME_SLACK]) < ANGLE)
