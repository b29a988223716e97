"""The LQR baseline: its gain against an independent design, its closed loop through the FMU.

Oracles: the linearisation at upright written out by hand from the README's
equations (M0 q'' = [tau, m2 g l2 theta2] with the constant mass matrix at
theta2 = 0), the zero-order hold as the power series of the matrix
exponential, and the Riccati *difference* equation iterated to its fixed
point: none of them is the module's central differences, ``expm`` or
``solve_discrete_are``.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from contract import TORQUE_COLUMNS
from numpy.testing import assert_allclose

from controllers.lqr import LqrWeights, design_gain, linearise_upright
from cosim.api import simulate
from cosim.config import make_scenario
from cosim.studies.sweep import stabilized

H = 0.01


def _by_hand(p):
    """(A, B) at upright from the constant mass matrix and the gravity stiffness."""
    m0 = np.array(
        [[p.I1 + p.m2 * p.l1**2, p.m2 * p.l1 * p.l2], [p.m2 * p.l1 * p.l2, p.I2 + p.m2 * p.l2**2]]
    )
    inv = np.linalg.inv(m0)
    a = np.zeros((4, 4))
    a[0, 2] = a[1, 3] = 1.0
    a[2:, 1] = inv @ [0.0, p.m2 * p.g * p.l2]
    b = np.zeros((4, 1))
    b[2:, 0] = inv @ [1.0, 0.0]
    return a, b


def _zoh_series(a, b, h, terms=40):
    """A_d = sum (A h)^k / k!, B_d = sum A^k h^(k+1) / (k+1)! B."""
    a_d, s = np.zeros_like(a), np.zeros_like(a)
    term = np.eye(len(a))
    for k in range(terms):
        a_d += term
        s += term * h / (k + 1)
        term = term @ a * h / (k + 1)
    return a_d, s @ b


def _riccati_iteration(a, b, q, r, tol=1e-14, max_iter=1_000_000):
    p = q.copy()
    for _ in range(max_iter):
        k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        nxt = q + a.T @ p @ (a - b @ k)
        if np.max(np.abs(nxt - p)) <= tol * np.max(np.abs(nxt)):
            return np.linalg.solve(r + b.T @ nxt @ b, b.T @ nxt @ a)[0]
        p = nxt
    raise AssertionError("the Riccati iteration did not converge")


@pytest.fixture(scope="module")
def demo():
    return make_scenario("demo", controller="lqr")


def test_linearisation_equals_the_hand_derivation(demo):
    a, b = linearise_upright(demo.controller_model())
    a_ref, b_ref = _by_hand(demo.controller_model())
    # central differences of step 1e-6 rad: truncation ~1e-12, rounding ~1e-10 relative
    assert_allclose(np.array(a), a_ref, rtol=1e-8, atol=1e-9)
    assert_allclose(np.array(b), b_ref[:, 0], rtol=1e-12)


def test_a_torque_limit_does_not_change_the_linear_model(demo):
    """B is the input gain of small torques: a limit below the 1 N.m difference
    that measures it (as the swing-up preset has) must not scale it."""
    model = demo.controller_model()
    limited = model.with_values(tau_max=0.05)
    assert linearise_upright(limited) == linearise_upright(model)
    b_ref = _by_hand(model)[1][:, 0]
    # as in test_linearisation_equals_the_hand_derivation: rounding of one difference
    assert_allclose(np.array(linearise_upright(limited)[1]), b_ref, rtol=1e-12)


@pytest.mark.parametrize("weights", [LqrWeights(), LqrWeights(5.0, 50.0, 1.0, 0.5, 0.2)])
def test_gain_equals_an_independent_design(demo, weights):
    model = demo.controller_model()
    a_d, b_d = _zoh_series(*_by_hand(model), H)
    k_ref = _riccati_iteration(a_d, b_d, np.diag(weights.q_diagonal), np.array([[weights.r]]))
    # the linearisation's 1e-8 relative error, propagated through the Riccati solution
    assert_allclose(design_gain(model, H, weights), k_ref, rtol=1e-6)


def test_the_model_is_the_estimated_one_not_the_plant(demo):
    # +15 % model error: a gain designed on the true plant differs
    k_model = design_gain(demo.controller_model(), H)
    k_plant = design_gain(demo.plant.model_estimate(0.0), H)
    assert np.max(np.abs(np.subtract(k_model, k_plant))) > 1e-3


def test_linearised_closed_loop_is_inside_the_unit_circle(demo):
    for params in (demo.controller_model(), demo.plant):  # the model, and the true plant
        a_d, b_d = _zoh_series(*_by_hand(params), H)
        k = np.array(design_gain(demo.controller_model(), H))
        eig = np.linalg.eigvals(a_d - b_d @ k[None, :])
        assert np.max(np.abs(eig)) < 1.0, eig


def test_closed_loop_through_the_fmu_stabilises_the_demo(plant_fmu, demo):
    result = simulate(demo, plant_fmu)
    assert not result.diverged
    assert stabilized(result)
    f = result.frame
    assert abs(f["theta1"].iloc[-1]) < 1e-6  # back to theta1_ref = 0 rad
    assert f["tau"].notna().all()
    assert list(f.columns) == list(TORQUE_COLUMNS)  # it logs nothing but the torque


def test_it_tracks_the_base_set_point(plant_fmu):
    # at rest with theta2 = 0 the only equilibrium of the damped plant is theta1 = ref
    result = simulate(
        make_scenario("demo", controller="lqr", theta1_ref=0.5, t_end=15.0), plant_fmu
    )
    assert_allclose(result.frame["theta1"].iloc[-1], 0.5, atol=1e-4)


def test_cli_writes_tau_and_no_smc_columns(plant_fmu, tmp_path):
    out = tmp_path / "lqr.csv"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim",
            "run",
            "--controller",
            "lqr",
            "--controller-param",
            "q_theta2=20",
            "--t-end",
            "2",
            "--fmu",
            str(plant_fmu),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == ",".join(f'"{c}"' for c in TORQUE_COLUMNS)  # the LQR logs no s, d_hat
    frame = pd.read_csv(out)
    model = make_scenario("demo").controller_model()
    k = design_gain(model, H, LqrWeights(q_theta2=20.0))
    x = frame[["theta1", "theta2", "omega1", "omega2"]].to_numpy()
    assert_allclose(frame["tau"].to_numpy(), -(x @ np.array(k)), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(
    "setting, needle",
    [
        ("r=0", "r must be > 0"),
        ("q_theta2=-1", "q_theta2 must be >= 0"),
        ("q_omega1=abc", "is not a number"),
        ("q_omega1=nan", "not a finite number"),
        ("k=1", "unknown parameter 'k'"),
    ],
)
def test_bad_weights_are_refused(tmp_path, setting, needle):
    out = tmp_path / "x.csv"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim",
            "run",
            "--controller",
            "lqr",
            "--backend",
            "python",
            "--controller-param",
            setting,
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert p.returncode == 2, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and needle in p.stderr, p.stderr
    assert not out.exists()


@pytest.mark.parametrize(
    "weights, message",
    [
        ({"r": 0.0}, "r must be > 0, got 0.0"),
        ({"r": -1.0}, "r must be > 0, got -1.0"),
        ({"q_theta2": -1.0}, "q_theta2 must be >= 0, got -1.0"),
        ({"q_omega2": -1e-300}, "q_omega2 must be >= 0, got -1e-300"),
        ({"q_omega1": math.nan}, "q_omega1 must be a finite number, got nan"),
        ({"q_theta1": math.inf}, "q_theta1 must be a finite number, got inf"),
        ({"r": True}, "r must be a finite number, got True"),
        ({"q_theta2": "1"}, "q_theta2 must be a finite number, got '1'"),
    ],
)
def test_a_weight_out_of_its_range_is_refused_by_name(weights, message):
    with pytest.raises(ValueError) as info:
        LqrWeights(**weights)
    assert str(info.value) == message


def test_the_weights_at_their_bounds_are_taken():
    """Q may be zero (a state left unweighted), R any positive value."""
    w = LqrWeights(q_theta1=0.0, q_theta2=0.0, q_omega1=0.0, q_omega2=0.0, r=1e-300)
    assert w.q_diagonal == (0.0, 0.0, 0.0, 0.0) and w.r == 1e-300


def test_each_weight_states_its_unit_and_meaning():
    """What the command line's --list-params and the docs print (controllers.protocol)."""
    from controllers.lqr import LqrController
    from controllers.protocol import parameter_table

    info = {p.name: p for p in parameter_table(LqrController)}
    assert list(info) == ["q_theta1", "q_theta2", "q_omega1", "q_omega2", "r"]
    assert [info[n].default for n in info] == [1.0, 10.0, 0.1, 0.1, 1.0]
    assert info["q_theta1"].unit == "1/rad2" and info["r"].unit == "1/(N2.m2)"
    assert info["q_omega1"].unit == "s2/rad2"
    assert info["r"].description == "weight R of the torque"
    assert all(p.description for p in info.values())


def test_from_scenario_designs_with_the_weights_given(demo):
    from controllers.lqr import LqrController

    scenario = make_scenario("demo")
    heavy = LqrWeights(q_theta2=50.0)
    given = LqrController.from_scenario(scenario, heavy)
    assert given.gain == design_gain(scenario.controller_model(), scenario.step, heavy)
    assert LqrController.from_scenario(scenario).gain == design_gain(
        scenario.controller_model(), scenario.step
    )
    assert given.gain != LqrController.from_scenario(scenario).gain


def test_a_weight_field_carries_its_default_unit_and_description():
    """The field factory runs when the class is made; called again here."""
    from controllers.lqr import _weight

    f = _weight(2.5, "1/rad2", "some weight")
    assert f.default == 2.5
    assert dict(f.metadata) == {"unit": "1/rad2", "description": "some weight"}
