"""The loop's divergence paths: the row that is logged and the exit status of ``run``.

README: a run diverges at the first t_k where an output is not finite or
|theta2| > pi/2, where the controller's input gain M_s is zero, or when the
FMU discards the step that should reach t_k.  That row has the measured
outputs (none after a discarded step) and empty controller columns, the run
stops, ``run`` keeps the CSV and exits with 3 (``diverged at t = ...``).

Each path is reached with the real code: M_s = 0 by a gain alpha_u that makes
it vanish at the initial state; a discarded step by a torque so large
(zeta = 1e300 with sgn) that the state overflows in the FMU's step; a
non-finite output only through a plant driver (the project's FMU never
outputs one: it discards the step instead), so through a stand-in driver.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from contract import SMC_COLUMNS as COLUMNS
from furuta_model import PendulumParameters

from controllers import ControllerGains, SlidingModeController
from cosim import cli
from cosim import plant as plant_module
from cosim.config import make_scenario
from cosim.loop import run_closed_loop
from cosim.plant import PythonPlant
from cosim.run_rules import divergence_reason

CONTROLLER_COLUMNS = ["tau", "s", "d_hat", "kappa"]
STATE_COLUMNS = ["theta1", "theta2", "omega1", "omega2"]


def run_cli(args, cwd, monkeypatch, capsys):
    monkeypatch.chdir(cwd)
    status = cli.main(["run", *map(str, args)])
    return status, capsys.readouterr().err


def alpha_u_with_zero_input_gain(theta2: float) -> float:
    """alpha_u for which M_s = alpha_a b1 + alpha_u b2 is exactly 0.0 at (0, theta2, 0, 0).

    b = M^-1 [1, 0]^T = [m22, -m12] / det M of the controller's model (demo:
    m2 l1 l2 I1 I2 x 1.15), written out here, so alpha_u = alpha_a m22 / m12;
    of that value and its floating-point neighbours, the one that gives
    exactly 0.0 (a rounding of +-1 ulp would be a tiny, finite M_s).
    """
    p = PendulumParameters().model_estimate(0.15)
    m12 = p.m2 * p.l1 * p.l2 * math.cos(theta2)
    m22 = p.I2 + p.m2 * p.l2**2
    guess = 0.1 * m22 / m12
    gains = dict(lambda_u=3.0)
    for k in range(-4, 5):
        alpha_u = guess
        for _ in range(abs(k)):
            alpha_u = math.nextafter(alpha_u, math.copysign(math.inf, k))
        ctrl = SlidingModeController(p, ControllerGains(alpha_u=alpha_u, **gains))
        if ctrl.sliding_model((0.0, theta2, 0.0, 0.0))[0] == 0.0:
            return alpha_u
    pytest.fail(f"no alpha_u near {guess!r} gives M_s = 0.0 exactly at theta2 = {theta2}")


@pytest.mark.parametrize("backend", ["python", "fmu"])
def test_zero_input_gain_diverges_at_that_row(backend, plant_fmu, tmp_path, monkeypatch, capsys):
    theta2 = 0.01
    alpha_u = alpha_u_with_zero_input_gain(theta2)
    out = tmp_path / "ms.csv"
    status, err = run_cli(
        [
            "--backend",
            backend,
            "--fmu",
            plant_fmu,
            "--theta2-0",
            theta2,
            "--alpha-u",
            repr(alpha_u),
            "--out",
            out,
        ],
        tmp_path,
        monkeypatch,
        capsys,
    )
    assert status == 3, err
    assert "diverged at t = 0 s" in err and "M_s = 0.0" in err
    frame = pd.read_csv(out)
    assert len(frame) == 1
    row = frame.iloc[0]
    assert row["time"] == 0.0
    assert row[STATE_COLUMNS].tolist() == [0.0, theta2, 0.0, 0.0]
    assert row[CONTROLLER_COLUMNS].isna().all()


@pytest.mark.parametrize("backend", ["python", "fmu"])
def test_a_state_where_the_law_overflows_diverges_at_that_row(
    backend, plant_fmu, tmp_path, monkeypatch, capsys
):
    """omega1(0) = 1e200 is finite, but the law's f_s overflows (tau = nan) and so would the
    RBF's ((s - c) / w) ** 2: a divergence with the law's reason, not a traceback."""
    out = tmp_path / "huge.csv"
    status, err = run_cli(
        ["--backend", backend, "--fmu", plant_fmu, "--omega1-0", "1e200", "--out", out],
        tmp_path,
        monkeypatch,
        capsys,
    )
    assert status == 3, err
    assert (
        "diverged at t = 0 s (control law's output is not finite at the measured state "
        "(0.0, 0.2, 1e+200, 0.0): tau = nan"
    ) in err
    assert "Traceback" not in err
    frame = pd.read_csv(out)
    assert len(frame) == 1
    assert frame.iloc[0][STATE_COLUMNS].tolist() == [0.0, 0.2, 1e200, 0.0]
    assert frame.iloc[0][CONTROLLER_COLUMNS].isna().all()


# s(0) = alpha_a omega1 + alpha_u omega2 = 0.1 * 0.5 - 0.05 = 0.0 exactly
# (0.1 * 0.5 is the double of 0.05): sgn(0) = 0 keeps the first torque small;
# from t_1 on, s != 0 and tau = -kappa sgn(s) / M_s ~ 1e298 N m, which makes
# the state overflow within the FMU's next step.
DISCARD_ARGS = [
    "--controller",
    "smc-sgn",
    "--theta2-0",
    "0",
    "--omega1-0",
    "0.5",
    "--omega2-0",
    "-0.05",
    "--zeta",
    "1e300",
    "--t-end",
    "1",
]


@pytest.mark.parametrize("backend", ["python", "fmu"])
def test_a_discarded_step_ends_the_run_with_an_empty_row_at_the_next_point(
    backend, plant_fmu, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "discard.csv"
    status, err = run_cli(
        ["--backend", backend, "--fmu", plant_fmu, *DISCARD_ARGS, "--out", out],
        tmp_path,
        monkeypatch,
        capsys,
    )
    assert status == 3, err
    assert "diverged at t = 0.02 s (the plant discarded the step from t = 0.01 s)" in err
    frame = pd.read_csv(out)
    assert frame["time"].tolist() == [0.0, 0.01, 0.02]
    assert np.isfinite(frame.iloc[:2].to_numpy()).all()
    assert frame.iloc[1]["tau"] > 1e290  # the torque of the discarded step
    assert frame.iloc[2][list(COLUMNS[1:])].isna().all()  # t_(k+1), nothing measured


class NanAfter:
    """A plant driver (the interface of :mod:`cosim.plant`) whose outputs turn NaN.

    It wraps the real in-process slave and replaces ``which`` output by NaN
    from step ``k`` on, as a third-party plant with a broken integrator would.
    """

    def __init__(self, k: int, which: int, value: float = math.nan):
        self._plant = PythonPlant()
        self.k, self.which, self.value = k, which, value
        self.steps = 0

    def initialize(self, params, x0, start_time=0.0):
        self._plant.initialize(params, x0, start_time)

    def outputs(self):
        y = list(self._plant.outputs())
        if self.steps >= self.k:
            y[self.which] = self.value
        return tuple(y)

    def do_step(self, t, h, tau):
        self.steps += 1
        return self._plant.do_step(t, h, tau)

    def close(self):
        self._plant.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


@pytest.mark.parametrize("which", range(4))
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_non_finite_output_ends_the_run_at_that_row(which, value):
    plant = NanAfter(k=7, which=which, value=value)
    result = run_closed_loop(make_scenario("demo", t_end=1.0), plant)
    assert result.diverged_at == pytest.approx(0.07, abs=1e-12)
    assert result.reason == "an output is not finite"
    frame = result.frame
    assert len(frame) == 8
    last = frame.iloc[-1]
    assert last[CONTROLLER_COLUMNS].isna().all()
    measured = last[STATE_COLUMNS].to_numpy()
    assert not math.isfinite(measured[which])
    assert np.isfinite(np.delete(measured, which)).all()  # the other outputs are logged
    assert np.isfinite(frame.iloc[:-1].to_numpy()).all()


def test_a_non_finite_output_is_exit_3_with_the_csv_kept(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(plant_module, "open_plant", lambda *a, **k: NanAfter(k=3, which=1))
    out = tmp_path / "nan.csv"
    status, err = run_cli(
        ["--backend", "python", "--t-end", "1", "--out", out], tmp_path, monkeypatch, capsys
    )
    assert status == 3, err
    assert "diverged at t = 0.03 s (an output is not finite)" in err
    frame = pd.read_csv(out)
    assert len(frame) == 4 and math.isnan(frame.iloc[-1]["theta2"])
    assert frame.iloc[-1][["theta1", "omega1", "omega2"]].notna().all()
    assert frame.iloc[-1][CONTROLLER_COLUMNS].isna().all()


@pytest.mark.parametrize("theta2", [math.pi / 2, -math.pi / 2])
def test_theta2_exactly_at_the_horizontal_has_not_yet_fallen(theta2):
    """|theta2| > pi/2 diverges; pi/2 itself does not (the limit is strict)."""
    result = run_closed_loop(
        make_scenario("demo", t_end=0.02, theta2_0=theta2, controller="smc-sat"), PythonPlant()
    )
    assert not math.isnan(result.frame.iloc[0]["tau"])
    beyond = math.nextafter(theta2, 2 * theta2)
    result = run_closed_loop(
        make_scenario("demo", t_end=0.02, theta2_0=beyond, omega1_0=0.3), PythonPlant()
    )
    assert result.diverged_at == 0.0 and result.reason == "|theta2| = 1.571 rad > pi/2"
    assert len(result.frame) == 1 and math.isnan(result.frame.iloc[0]["tau"])
    # the rule the system master applies to the outputs it reads (cosim/system.py)
    assert divergence_reason((0.0, theta2, 0.3, 0.0)) == ""
    assert divergence_reason((0.0, beyond, 0.3, 0.0)) == "|theta2| = 1.571 rad > pi/2"
    assert divergence_reason((0.0, 2.5, math.inf, 0.0)) == "an output is not finite"


@pytest.mark.parametrize("backend", ["python", "fmu"])
def test_a_run_from_a_later_start_time_is_the_same_run_shifted(backend, plant_fmu):
    """``start_time`` t0 reaches the plant (its clock), the rows are t0 + k h, k = 0..N,
    and as nothing depends on the time itself the states are those of a run from 0."""
    scenario = make_scenario("demo", t_end=0.5)
    results = []
    for t0 in (0.0, 2.0):
        with plant_module.open_plant(backend, plant_fmu) as plant:
            results.append(run_closed_loop(scenario, plant, start_time=t0))
    from_zero, later = results
    assert not later.diverged and later.diverged_at is None and later.reason == ""
    assert len(later.rows) == scenario.n_steps + 1 == 51
    # t_k = t0 + k h computed, never accumulated
    assert [r[0] for r in later.rows] == [2.0 + k * 0.01 for k in range(51)]
    assert [r[1:] for r in later.rows] == [r[1:] for r in from_zero.rows]
