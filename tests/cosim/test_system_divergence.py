"""The system master (``cosim/system.py``) on the divergence paths of the README.

A run of the plant FMU and the controller FMU diverges like the
Python-controller run: at the first t_k with |theta2| > pi/2 (the paper
preset), at t_(k+1) after a step the plant discards (the overflow scenario of
``tests/cosim/test_divergence.py``), or where the controller FMU's outputs are not
finite (M_s = 0: it says so and outputs NaN).  The oracle is the Gauss-Seidel
Python master of the same scenario (``cosim.simulate``), which the
README says the system run equals.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cosim.config import make_scenario
from cosim.api import simulate
from cosim.system import SystemFileError, closed_loop_system, run_system

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build"
CONTROLLER_COLUMNS = ["tau", "s", "d_hat", "kappa"]


@pytest.fixture(scope="module")
def fmu_dir():
    for name in ("FurutaPendulum.fmu", "SmcAnnController.fmu"):
        if not (BUILD / name).is_file():
            pytest.skip(f"{BUILD / name} not built: run 'make fmu'")
    return BUILD


def quiet(*_):
    pass


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_the_paper_preset_diverges_at_the_python_masters_row(fmu_dir, coupling):
    scenario = make_scenario("paper", controller="smc-sat")
    expected = simulate(scenario, backend="python")
    got = run_system(closed_loop_system(scenario), fmu_dir, coupling, log=quiet)
    if coupling == "gauss-seidel":
        assert got.diverged_at == pytest.approx(expected.diverged_at, abs=1e-12)
    else:  # one step of delay (README): later, still within a fraction of a second
        assert expected.diverged_at < got.diverged_at < 0.2
    assert "> pi/2" in got.reason
    last = got.frame.iloc[-1]
    assert last[CONTROLLER_COLUMNS].isna().all() and abs(last["theta2"]) > math.pi / 2
    assert np.isfinite(got.frame.iloc[:-1].to_numpy()).all()
    if coupling == "gauss-seidel":
        np.testing.assert_allclose(got.frame.to_numpy(), expected.frame.to_numpy(),
                                   rtol=0, atol=1e-12)


def test_a_discarded_plant_step_ends_the_run_at_the_next_point(fmu_dir):
    scenario = make_scenario("demo", controller="smc-sgn", theta2_0=0.0, omega1_0=0.5,
                             omega2_0=-0.05, zeta=1e300, t_end=1.0)
    got = run_system(closed_loop_system(scenario), fmu_dir, log=quiet)
    assert got.diverged_at == pytest.approx(0.02, abs=1e-12)
    assert got.reason == "plant discarded the step from t = 0.01 s"
    assert got.frame["time"].tolist() == pytest.approx([0.0, 0.01, 0.02], abs=1e-12)
    assert got.frame.iloc[-1].drop("time").isna().all()
    assert np.isfinite(got.frame.iloc[:2].to_numpy()).all()


def test_non_finite_controller_outputs_end_the_run(fmu_dir):
    from test_divergence import alpha_u_with_zero_input_gain

    alpha_u = alpha_u_with_zero_input_gain(0.01)
    scenario = make_scenario("demo", theta2_0=0.01, alpha_u=alpha_u, t_end=1.0)
    messages = []
    got = run_system(closed_loop_system(scenario), fmu_dir,
                     log=lambda i, status, c, msg: messages.append((i, status, msg)))
    assert got.diverged_at == 0.0
    assert got.reason == "the controller's outputs are not finite"
    assert len(got.frame) == 1 and got.frame.iloc[0][CONTROLLER_COLUMNS].isna().all()
    assert got.frame.iloc[0]["theta2"] == 0.01
    # RunResult.rows holds floats: the empty controller columns are NaN, as in the loop's
    assert all(isinstance(v, float) for row in got.rows for v in row), got.rows
    assert all(math.isnan(v) for v in got.rows[0][5:])
    assert any(i == "controller" and status == "warning" and "M_s" in msg
               for i, status, msg in messages), messages


def test_a_stop_time_off_the_step_grid_and_an_unknown_coupling_are_refused(fmu_dir):
    desc = closed_loop_system(make_scenario("demo", t_end=1.0))
    with pytest.raises(SystemFileError, match="stop time 1.005 s is not a whole number of "
                                              "steps of 0.01 s"):
        run_system(replace(desc, stop_time=1.005), fmu_dir, log=quiet)
    with pytest.raises(SystemFileError, match="unknown coupling 'gs'; known: gauss-seidel, "
                                              "jacobi"):
        run_system(desc, fmu_dir, "gs", log=quiet)
    got = run_system(replace(desc, start_time=0.5, stop_time=1.0), fmu_dir, log=quiet)
    assert got.frame["time"].iloc[0] == 0.5 and len(got.frame) == 51


@pytest.mark.parametrize("steps, off, on_grid", [
    (100, 1e-8, True),     # within the tolerance 1e-9 x 100 steps
    (1, 1.5e-9, False),    # beyond 1e-9 x max(1, 1) steps
    (1, 0.5e-9, True),     # within it
])
def test_the_stop_time_grid_rule_is_the_scenarios(fmu_dir, steps, off, on_grid):
    """A stop time counts as a whole number of steps by the rule of a scenario's t_end
    (cosim.config: within 1e-9 x max(1, steps) steps); such a run has steps + 1 rows."""
    from cosim.config import ScenarioError

    h = 0.01
    stop = h * (steps + off)
    try:
        make_scenario("demo", t_end=stop, step=h)
        scenario_accepts = True
    except ScenarioError:
        scenario_accepts = False
    assert scenario_accepts is on_grid
    desc = replace(closed_loop_system(make_scenario("demo", t_end=1.0)), stop_time=stop)
    if on_grid:
        got = run_system(desc, fmu_dir, log=quiet)
        assert not got.diverged and len(got.rows) == steps + 1
    else:
        with pytest.raises(SystemFileError, match="is not a whole number of steps of 0.01 s"):
            run_system(desc, fmu_dir, log=quiet)


def test_a_system_without_the_controllers_outputs_is_refused(fmu_dir):
    """The master logs the plant's outputs and the controller's tau, s, d_hat, kappa."""
    desc = closed_loop_system(make_scenario("demo", t_end=1.0))
    plant_only = replace(desc, components=(desc.component("plant"),), connections=())
    with pytest.raises(SystemFileError) as info:
        run_system(plant_only, fmu_dir, log=quiet)
    assert str(info.value) == "no component has an output 'tau' to log"
