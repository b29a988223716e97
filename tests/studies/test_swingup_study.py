"""The swing-up study (``cosim.studies.swingup_study``) and the sweep's sensor axes.

Oracles: the study's draws are the sweep's Monte Carlo draws
(``numpy.random.default_rng(seed)``, uniform in [-0.15, 0.15)) recomputed
here; each row's success is recomputed from a run of the same scenario with
numpy's own wrapping of theta2; the sweep's columns without a sensor are the
columns written before the sensor existed, listed here.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

import cosim
from cosim.config import make_scenario
from cosim.studies import swingup_study
from cosim.studies.sweep import build_spec, plan_runs

#: Draws of the test's study: enough for two models per initial angle, cheap (10 runs).
DRAWS, SEED = 2, 5


def test_the_study_runs_every_draw_from_every_angle_and_scores_it(plant_fmu, tmp_path):
    rows = swingup_study.study(DRAWS, SEED, plant_fmu)
    cols = swingup_study.COLUMNS
    assert len(rows) == DRAWS * len(swingup_study.INITIAL_ANGLES)
    draws = np.random.default_rng(SEED).uniform(-1.0, 1.0, size=(1, DRAWS, 5))[0] * 0.15
    for r in rows:
        errors = r[cols.index("model_error.m2") : cols.index("model_error.I2") + 1]
        assert_allclose(errors, draws[r[cols.index("draw")]], rtol=0, atol=0)
    angles = sorted({r[cols.index("theta2_0")] for r in rows})
    assert_allclose(angles, [math.pi + d for d in (-0.1, -0.05, 0.0, 0.05, 0.1)], rtol=1e-15)
    # one row's success recomputed independently
    r = rows[-1]
    scenario = replace(
        make_scenario("swingup", theta2_0=r[cols.index("theta2_0")]),
        model_errors=tuple(zip(("m2", "l1", "l2", "I1", "I2"), map(float, draws[r[1]]))),
    )
    columns = cosim.simulate(scenario, plant_fmu).columns()
    t, theta2 = columns["time"], np.mod(columns["theta2"] + math.pi, 2 * math.pi) - math.pi
    held = bool(np.all(np.abs(theta2[t >= t[-1] - 2.0 - 1e-9]) < 0.02))
    assert r[cols.index("success")] == float(held)
    assert max(r[cols.index("peak_tau")] for r in rows) <= 0.3
    text = swingup_study.summary(rows, DRAWS, SEED)
    n_ok = sum(r[cols.index("success")] for r in rows)
    assert text.startswith(f"swing-up study: {n_ok:.0f} of {len(rows)} runs succeed")


def test_bad_study_input_is_exit_status_2(tmp_path, capsys):
    assert swingup_study.main(["--draws", "0", "--out", str(tmp_path / "s.csv")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert not (tmp_path / "s.csv").exists()


#: The scenario columns of a demo sweep, as written before the sensor existed.
DEMO_COLUMNS = (
    "controller",
    "theta1_0",
    "theta2_0",
    "omega1_0",
    "omega2_0",
    "theta1_ref",
    "param_error",
    "alpha_a",
    "alpha_u",
    "lambda_a",
    "lambda_u",
    "phi",
    "psi",
    "zeta",
    "delta",
    "eta",
    "t_end",
    "step",
)


def test_without_a_sensor_the_sweep_keeps_its_columns():
    spec = build_spec(["theta2_0=0.1,0.2"], ["smc-ann"])
    assert not spec.uses_sensor
    assert spec.scenario_columns()[: len(DEMO_COLUMNS)] == DEMO_COLUMNS
    assert spec.scenario_columns()[len(DEMO_COLUMNS)].startswith("plant.")


def test_a_sensor_axis_reaches_the_runs_and_its_columns():
    spec = build_spec(["encoder_counts=0,2048", "rate_filter=0.01"], ["smc-sat"])
    assert spec.uses_sensor
    runs = plan_runs(spec)
    cols = spec.scenario_columns()
    assert [r.scenario.sensor.encoder_counts for r in runs] == [0, 2048]
    assert all(r.scenario.sensor.rate_filter == 0.01 for r in runs)
    assert [r.settings[cols.index("encoder_counts")] for r in runs] == [0, 2048]
    assert build_spec([], ["swingup"], preset="swingup").uses_sensor  # the preset has one


@pytest.mark.slow
def test_the_docs_study_figures_are_the_studys(plant_fmu):
    """The swing-up page quotes the study with its default seed: those numbers, recomputed."""
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "docs" / "swingup.md").read_text(
        encoding="utf-8"
    )
    rows = swingup_study.study(swingup_study.DEFAULT_DRAWS, swingup_study.DEFAULT_SEED, plant_fmu)
    cols = swingup_study.COLUMNS
    ok = [r for r in rows if r[cols.index("success")] == 1.0]
    times = [r[cols.index("catch_time")] for r in ok]
    quoted = " ".join(readme.split())
    assert f"gets {len(ok)} of {len(rows)} runs" in quoted
    assert (f"median of {np.median(times):.2f} s, at most {max(times):.2f} s") in quoted


def test_a_full_circle_run_is_stabilised_on_theta2_wrapped():
    """Balanced two turns from upright: stabilised only when theta2 is wrapped."""
    from cosim.run_rules import RunResult
    from cosim.studies.sweep.execute import stabilized

    rows = [(k * 0.01, 0.0, 4 * math.pi + 0.001, 0.0, 0.0, 0.0) for k in range(301)]
    result = RunResult(rows)
    assert stabilized(result, wrap=True) and not stabilized(result, wrap=False)
    off = RunResult([(t, a, b + 0.1, c, d, u) for t, a, b, c, d, u in rows])
    assert not stabilized(off, wrap=True)


def test_the_study_is_a_sweep_with_the_same_draws_from_every_angle():
    """The study's spec: the angles as the grid, the draws common to every grid point
    (the first point's, recomputed here from default_rng), run order angle x draw."""
    spec = swingup_study.study_spec(DRAWS, SEED)
    assert spec.common_draws and spec.preset == "swingup" and spec.controllers == ("swingup",)
    runs = plan_runs(spec)
    draws = np.random.default_rng(SEED).uniform(-1.0, 1.0, size=(1, DRAWS, 5))[0] * 0.15
    assert [r.scenario.initial_state.theta2 for r in runs] == [
        a for a in swingup_study.INITIAL_ANGLES for _ in range(DRAWS)
    ]
    for k, run in enumerate(runs):
        assert_allclose([v for _, v in run.scenario.model_errors], draws[k % DRAWS], rtol=0, atol=0)
    # without common draws each grid point draws its own
    own = plan_runs(replace(spec, common_draws=False))
    assert own[DRAWS].scenario.model_errors != runs[DRAWS].scenario.model_errors


def test_common_draws_need_monte_carlo():
    from cosim.studies.sweep import SweepSpecError

    with pytest.raises(SweepSpecError, match="common draws need Monte Carlo"):
        build_spec(["theta2_0=0.1,0.2"], ["smc-ann"], common_draws=True)


def test_a_failed_run_is_exit_status_1_and_no_file(plant_fmu, tmp_path, capsys):
    """The controller FMU given as the plant: every run fails (the plant lacks the
    variables), the study says which in one line and writes nothing."""
    out = tmp_path / "s.csv"
    controller_fmu = plant_fmu.parent / "SmcAnnController.fmu"
    assert (
        swingup_study.main(["--draws", "1", "--fmu", str(controller_fmu), "--out", str(out)]) == 1
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: run 0 failed:") and "lacks" in err
    assert not out.exists()


@pytest.mark.slow
def test_on_dask_the_study_gives_the_same_rows(plant_fmu):
    # assert_equal: a run that never caught has a NaN catch time in both
    np.testing.assert_equal(
        swingup_study.study(1, SEED, plant_fmu, workers=2),
        swingup_study.study(1, SEED, plant_fmu, workers=0),
    )
