"""Tests of ``python -m cosim sweep`` (:mod:`cosim.studies.sweep`).

Oracles independent of the code under test: the Cartesian product and
linspace written out here; a single ``simulate`` run of a scenario rebuilt
from the CSV row's columns with ``make_scenario``, its ``compute_metrics``
and a stabilisation check written here; the uninterrupted sweep's file for
the resumed ones; the in-process sweep's file for the Dask ones.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
import signal
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from furuta_model import UNCERTAIN_PARAMETERS, parameter_names
from numpy.testing import assert_allclose, assert_array_equal

from controllers import gain_names
from cosim.api import simulate
from cosim.config import SCENARIO_KEYS, make_scenario
from cosim.studies.metrics import compute_metrics
from cosim.studies.sweep import (
    ALL_CONTROLLERS,
    OUTCOME_COLUMNS,
    InlineExecutor,
    SweepSpec,
    SweepSpecError,
    monte_carlo_draws,
    parse_controllers,
    parse_grid,
    plan_runs,
    read_finished,
    release_plants,
    run_sweep,
)

ROOT = Path(__file__).resolve().parents[2]

# Grid values are np.linspace values; linspace computes start + i * step, so
# interior points are a few ulp off the decimal values (relative 1e-15).
LINSPACE_RTOL = 1e-14
# A CSV value is written in shortest round-trip form and read back with
# float(): bit-identical, so the sweep's numbers must equal an identical
# computation exactly.
EXACT = 0.0
# Final window of the stabilisation criterion [s] and its band [rad] (the issue).
LAST_SECOND = 1.0
BAND = math.radians(1.0)
# Logged times are k h in floating point: a few ulp off the grid [s].
TIME_SLACK = 1e-9


def small_spec(**kw) -> SweepSpec:
    """36 short runs: 3 x 2 grid points x 2 samples x 3 controllers, 1.5 s each."""
    args = dict(
        preset="demo",
        axes=(parse_grid("theta2_0=-0.3:0.3:3"), parse_grid("omega2_0=-1,1")),
        monte_carlo=2,
        param_error_max=0.3,
        seed=7,
        t_end=1.5,
    )
    args.update(kw)
    return SweepSpec(**args)


def sweep_inline(spec, out, fmu, **kw):
    return run_sweep(spec, out, fmu, InlineExecutor(), progress=False, **kw)


# -- grid parsing ------------------------------------------------------------------


class TestParseGrid:
    def test_range_is_inclusive_and_evenly_spaced(self):
        axis = parse_grid("theta2_0=-0.3:0.3:7")
        assert axis.name == "theta2_0"
        assert len(axis.values) == 7
        assert axis.values[0] == -0.3 and axis.values[-1] == 0.3  # end points exact
        assert_allclose(
            axis.values, [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3], rtol=LINSPACE_RTOL, atol=1e-16
        )
        assert_allclose(np.diff(axis.values), 0.1, rtol=1e-13)

    def test_list_keeps_order(self):
        assert parse_grid("lambda_u=3,1,2.5").values == (3.0, 1.0, 2.5)
        assert parse_grid(" eta = 100 ").values == (100.0,)

    def test_single_point_range(self):
        assert parse_grid("theta2_0=0.2:0.2:1").values == (0.2,)

    def test_plant_and_model_error_axes(self):
        assert parse_grid("plant.m2=0.4:0.6:3").values == (0.4, 0.5, 0.6)
        assert parse_grid("model_error.I2=-0.1,0.1").name == "model_error.I2"
        assert parse_grid("param_error_max=0,0.2").values == (0.0, 0.2)

    @pytest.mark.parametrize(
        "text, needle",
        [
            ("foo=1,2", "unknown sweep setting 'foo'"),
            ("theta2-0=1,2", "did you mean 'theta2_0'"),
            ("m2=1,2", "did you mean 'plant.m2'"),
            ("plant.m1=1,2", "unknown sweep setting 'plant.m1'"),
            ("controller=1", "use --controllers"),
            ("theta2_0=", "empty range"),
            ("theta2_0", "expected NAME=START:STOP:COUNT"),
            ("=1,2", "expected NAME=START:STOP:COUNT"),
            ("theta2_0=0:1:0", "COUNT must be >= 1"),
            ("theta2_0=0:1:-3", "COUNT must be >= 1"),
            ("theta2_0=0:1:2.5", "not a whole number"),
            ("theta2_0=0:1:x", "not a whole number"),
            ("theta2_0=0:1", "START:STOP:COUNT"),
            ("theta2_0=0:1:2:3", "START:STOP:COUNT"),
            ("theta2_0=0.1:0.1:3", "empty range"),
            ("theta2_0=0:1:1", "COUNT = 1 needs START = STOP"),
            ("theta2_0=a:1:3", "'a' is not a number"),
            ("theta2_0=1,x", "'x' is not a number"),
            ("theta2_0=1,,2", "empty value"),
            ("theta2_0=nan", "not a finite number"),
            ("theta2_0=0:inf:3", "not a finite number"),
            ("theta2_0=1,2,1", "repeated value"),
        ],
    )
    def test_bad_axes_are_refused_with_a_message(self, text, needle):
        with pytest.raises(SweepSpecError, match=None) as info:
            parse_grid(text)
        assert needle in str(info.value)
        assert "\n" not in str(info.value)

    def test_controllers(self):
        assert parse_controllers("smc-sat,smc-ann") == ("smc-sat", "smc-ann")
        for bad, needle in (
            ("smc-x", "unknown controller"),
            ("smc-sat,,smc-ann", "empty"),
            ("", "empty"),
            ("smc-sat,smc-sat", "repeated"),
        ):
            with pytest.raises(SweepSpecError, match=needle):
                parse_controllers(bad)


class TestSpec:
    @pytest.mark.parametrize(
        "kwargs, needle",
        [
            ({"axes": (parse_grid("param_error_max=0,0.1"),)}, "add --monte-carlo"),
            (
                {"axes": (parse_grid("model_error.m2=0,0.1"),), "monte_carlo": 3},
                "Monte Carlo draws the model errors",
            ),
            (
                {"axes": (parse_grid("param_error=0,0.1"),), "monte_carlo": 3},
                "the draws replace it",
            ),
            ({"axes": (parse_grid("eta=1,2"), parse_grid("eta=3"))}, "given twice"),
            ({"axes": (parse_grid("t_end=1,2"),), "t_end": 3.0}, "both --t-end and a grid axis"),
            ({"monte_carlo": 2, "param_error_max": 1.0}, "in [0, 1)"),
            ({"monte_carlo": 2, "axes": (parse_grid("param_error_max=0.1,1.5"),)}, "in [0, 1)"),
            ({"monte_carlo": -1}, ">= 0"),
            ({"preset": "nope"}, "unknown preset"),
            ({"controllers": ("smc-x",)}, "unknown controller"),
            ({"t_end": -1.0}, "--t-end"),
        ],
    )
    def test_inconsistent_specs_are_refused(self, kwargs, needle):
        with pytest.raises(SweepSpecError, match=None) as info:
            SweepSpec(**kwargs)
        assert needle in str(info.value)

    def test_invalid_scenario_names_its_grid_point(self):
        spec = SweepSpec(axes=(parse_grid("phi=0.4,0"),))
        with pytest.raises(SweepSpecError, match="grid point phi=0: .*phi must be > 0"):
            plan_runs(spec)


# -- the runs --------------------------------------------------------------------


def test_runs_are_the_cartesian_product_in_order():
    axes = (parse_grid("theta2_0=0.1:0.3:3"), parse_grid("lambda_u=1,2,3,4"))
    controllers = ("smc-ann", "smc-sat")
    spec = SweepSpec(axes=axes, controllers=controllers, monte_carlo=5, seed=3)
    runs = plan_runs(spec)
    assert spec.n_runs == len(runs) == 3 * 4 * 5 * 2
    assert [r.index for r in runs] == list(range(len(runs)))
    columns = spec.scenario_columns()
    got = [
        (
            r.settings[columns.index("theta2_0")],
            r.settings[columns.index("lambda_u")],
            r.settings[columns.index("sample")],
            r.settings[columns.index("controller")],
        )
        for r in runs
    ]
    # first axis slowest, then the second, then the samples, controllers innermost
    expected = list(itertools.product(axes[0].values, axes[1].values, range(5), controllers))
    assert got == expected
    for r in runs:
        assert r.scenario.controller == r.settings[0]
        assert r.scenario.initial_state.theta2 == r.settings[columns.index("theta2_0")]
        assert r.scenario.params.lambda_u == r.settings[columns.index("lambda_u")]


def test_without_axes_one_run_per_controller_and_plant_axes_reach_the_plant():
    assert SweepSpec().n_runs == len(ALL_CONTROLLERS)
    runs = plan_runs(SweepSpec(axes=(parse_grid("plant.c1=0,0.01"),), controllers=("smc-sat",)))
    assert [r.scenario.plant.c1 for r in runs] == [0.0, 0.01]


def test_t_end_and_preset_reach_the_scenario():
    runs = plan_runs(SweepSpec(preset="paper", t_end=2.0, controllers=("smc-sat",)))
    assert runs[0].scenario == make_scenario("paper", controller="smc-sat", t_end=2.0)


class TestMonteCarlo:
    def test_same_seed_same_draws_other_seed_other_draws(self):
        a = monte_carlo_draws(small_spec())
        assert_array_equal(a, monte_carlo_draws(small_spec()))
        assert not np.array_equal(a, monte_carlo_draws(small_spec(seed=8)))
        assert a.shape == (6, 2, len(UNCERTAIN_PARAMETERS))

    def test_draws_are_within_the_bound_and_spread_over_it(self):
        spec = SweepSpec(monte_carlo=2000, param_error_max=0.25, seed=11)
        draws = monte_carlo_draws(spec)
        assert np.all(np.abs(draws) <= 0.25)
        # 10 000 uniform draws: the extremes come within 0.1 % of the bound.
        assert draws.max() > 0.249 and draws.min() < -0.249
        # the parameters are drawn independently: no correlation beyond sampling noise
        # Independent parameters: the sample correlation of n = 2000 independent
        # draws has a standard deviation 1/sqrt(n) = 0.022; 0.1 is 4.5 of them.
        corr = np.corrcoef(draws.reshape(-1, 5).T)
        assert np.all(np.abs(corr[np.triu_indices(5, 1)]) < 0.1)

    def test_bound_axis_scales_the_draws(self):
        spec = SweepSpec(axes=(parse_grid("param_error_max=0,0.1,0.4"),), monte_carlo=50, seed=2)
        draws = monte_carlo_draws(spec)
        assert np.all(draws[0] == 0.0)
        assert np.all(np.abs(draws[1]) <= 0.1) and np.all(np.abs(draws[2]) <= 0.4)

    def test_runs_carry_the_draws_shared_by_the_controllers_of_a_sample(self):
        spec = small_spec()
        draws = monte_carlo_draws(spec)
        runs = plan_runs(spec)
        columns = spec.scenario_columns()
        error_cols = [columns.index(f"model_error.{n}") for n in UNCERTAIN_PARAMETERS]
        for i, r in enumerate(runs):
            point, rest = divmod(i, spec.n_samples * len(spec.controllers))
            sample = rest // len(spec.controllers)
            expected = draws[point, sample]
            assert_array_equal([r.settings[c] for c in error_cols], expected)
            assert dict(r.scenario.model_errors) == dict(zip(UNCERTAIN_PARAMETERS, expected))
            model = r.scenario.controller_model()
            for name, e in zip(UNCERTAIN_PARAMETERS, expected):
                assert getattr(model, name) == getattr(r.scenario.plant, name) * (1 + e)

    def test_draws_do_not_depend_on_the_controllers(self):
        a = [r.scenario.model_errors for r in plan_runs(small_spec(controllers=("smc-ann",)))]
        b = [
            r.scenario.model_errors
            for r in plan_runs(small_spec())
            if r.scenario.controller == "smc-ann"
        ]
        assert a == b


# -- the output --------------------------------------------------------------------


def _expected_stabilized(result) -> int:
    f = result.frame
    last = f["time"] >= f["time"].iloc[-1] - LAST_SECOND - TIME_SLACK
    return int(not result.diverged and bool((f.loc[last, "theta2"].abs() < BAND).all()))


def _scenario_of_row(row: dict, preset: str):
    """The scenario of a CSV row, rebuilt from its columns alone."""
    overrides = {k: row[k] for k in SCENARIO_KEYS}
    plant = {n: row[f"plant.{n}"] for n in parameter_names()}
    scenario = make_scenario(preset, plant=plant, **overrides)
    errors = tuple((n, row[f"model_error.{n}"]) for n in UNCERTAIN_PARAMETERS)
    return replace(scenario, model_errors=errors)


@pytest.mark.slow
def test_metric_columns_equal_a_single_simulate_run(plant_fmu, tmp_path):
    # Monte Carlo draws, a plant axis and a gain axis; the paper gains from
    # 0.3 rad diverge, so divergent rows are covered as well.
    spec = SweepSpec(
        preset="paper",
        axes=(parse_grid("theta2_0=0.1,0.3"), parse_grid("plant.c1=0.003,0.006")),
        monte_carlo=2,
        param_error_max=0.2,
        seed=5,
        t_end=2.0,
    )
    out = tmp_path / "sweep.csv"
    sweep_inline(spec, out, plant_fmu)
    frame = pd.read_csv(out)
    assert list(frame.columns) == list(spec.columns())
    assert frame["diverged_at"].notna().any() and frame["diverged_at"].isna().any()
    for row in frame.to_dict("records"):
        scenario = _scenario_of_row(row, "paper")
        result = simulate(scenario, plant_fmu)
        expected = compute_metrics(result.frame, scenario.theta1_ref, result.diverged)
        for name, value in expected.items():
            got = row[name]
            if value is None:
                assert math.isnan(got), name
            else:
                assert_allclose(got, value, rtol=EXACT, atol=EXACT, err_msg=name)
        assert row["stabilized"] == _expected_stabilized(result)
        if result.diverged:
            assert_allclose(row["diverged_at"], result.diverged_at, rtol=EXACT, atol=EXACT)
        else:
            assert math.isnan(row["diverged_at"])


def test_csv_has_run_first_scenario_then_outcome(plant_fmu, tmp_path):
    spec = SweepSpec(axes=(parse_grid("theta2_0=0.2"),), controllers=("smc-sat",), t_end=3.0)
    out = tmp_path / "s.csv"
    summary = sweep_inline(spec, out, plant_fmu)
    assert summary.complete and summary.done == 1 and not summary.failed
    header = out.read_text().splitlines()[0].split(",")
    assert header[0] == "run" and header[1] == "controller"
    assert tuple(header[-len(OUTCOME_COLUMNS) :]) == OUTCOME_COLUMNS
    for name in (*gain_names(), *(f"plant.{n}" for n in parameter_names())):
        assert name in header
    row = pd.read_csv(out).iloc[0]
    assert row["stabilized"] == 1 and math.isnan(row["diverged_at"]) and row["t_end"] == 3.0


def test_inline_sweep_releases_its_fmu_instance(plant_fmu, tmp_path):
    import cosim.studies.sweep.cache as sweep_module

    sweep_inline(small_spec(monte_carlo=0, axes=()), tmp_path / "s.csv", plant_fmu)
    assert sweep_module._PLANTS == {}


def test_worker_plugin_teardown_releases_the_instances(plant_fmu):
    import cosim.studies.sweep.cache as sweep_module
    from cosim.studies.sweep.plugin import FmuCachePlugin

    data = plant_fmu.read_bytes()
    sweep_module.cached_plant(sweep_module.fmu_digest(data), data)
    assert len(sweep_module._PLANTS) == 1
    FmuCachePlugin().teardown(worker=None)
    assert sweep_module._PLANTS == {}
    assert release_plants() == 0


# -- resume ----------------------------------------------------------------------


class _Interrupting:
    """InlineExecutor that raises KeyboardInterrupt after ``after`` batches (Ctrl-C)."""

    def __init__(self, after: int):
        self.inner = InlineExecutor()
        self.workers = 0
        self.after = after

    def run(self, batches, fmu_bytes):
        for i, item in enumerate(self.inner.run(batches, fmu_bytes)):
            if i == self.after:
                raise KeyboardInterrupt
            yield item


@pytest.fixture
def reference(plant_fmu, tmp_path):
    """The uninterrupted small sweep's file."""
    out = tmp_path / "reference.csv"
    sweep_inline(small_spec(), out, plant_fmu)
    return out


def test_resume_after_a_kill_mid_row_gives_the_uninterrupted_file(plant_fmu, tmp_path, reference):
    lines = reference.read_text().splitlines(keepends=True)
    out = tmp_path / "cut.csv"
    # Rows out of order (as appended by workers) and a last row cut mid-way.
    kept = [lines[0], *lines[9:15], *lines[2:5], lines[20][:37]]
    out.write_text("".join(kept))
    summary = sweep_inline(small_spec(), out, plant_fmu, resume=True)
    assert summary.skipped == 9 and summary.done == len(lines) - 1 - 9
    assert out.read_bytes() == reference.read_bytes()


def test_ctrl_c_keeps_every_finished_run_sorted_and_resume_completes(
    plant_fmu, tmp_path, reference
):
    out = tmp_path / "s.csv"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(small_spec(), out, plant_fmu, _Interrupting(after=2), progress=False)
    lines = out.read_text().splitlines(keepends=True)
    ref_lines = reference.read_text().splitlines(keepends=True)
    assert len(lines) > 1
    assert lines == ref_lines[: len(lines)]  # the finished runs, sorted, complete
    summary = sweep_inline(small_spec(), out, plant_fmu, resume=True)
    assert summary.skipped == len(lines) - 1
    assert out.read_bytes() == reference.read_bytes()


def test_resume_of_a_complete_file_runs_nothing(plant_fmu, reference):
    before = reference.read_bytes()
    summary = sweep_inline(small_spec(), reference, plant_fmu, resume=True)
    assert summary.done == 0 and summary.skipped == small_spec().n_runs
    assert reference.read_bytes() == before


@pytest.mark.parametrize(
    "changed, needle",
    [
        ({"seed": 8}, "has model_error.m2 ="),
        ({"t_end": 2.0}, "has t_end = 1.5, this sweep gives 2.0"),
        (
            {"axes": (parse_grid("theta2_0=-0.3:0.3:4"), parse_grid("omega2_0=-1,1"))},
            "has theta2_0",
        ),
        ({"monte_carlo": 0}, "its columns differ (extra param_error_max, sample)"),
        ({"preset": "paper"}, "has lambda_u = 3.0, this sweep gives 1.0"),
        ({"monte_carlo": 1}, "run 3 has sample = 1, this sweep gives 0"),
        ({"controllers": ("smc-sat",)}, "run 0 has controller = smc-sgn, this sweep gives smc-sat"),
        (
            {"axes": (parse_grid("theta2_0=-0.3"), parse_grid("omega2_0=-1,1"))},
            "it has run 12, this sweep has runs 0..11",
        ),
    ],
)
def test_resume_refuses_a_file_of_another_specification(plant_fmu, reference, changed, needle):
    before = reference.read_bytes()
    with pytest.raises(SweepSpecError) as info:
        sweep_inline(small_spec(**changed), reference, plant_fmu, resume=True)
    assert needle in str(info.value) and "the specification differs" in str(info.value)
    assert reference.read_bytes() == before


def test_existing_file_needs_resume_or_overwrite(plant_fmu, reference):
    with pytest.raises(SweepSpecError, match="pass --resume"):
        sweep_inline(small_spec(), reference, plant_fmu)
    sweep_inline(small_spec(t_end=1.0), reference, plant_fmu, overwrite=True)
    assert pd.read_csv(reference)["t_end"].eq(1.0).all()


def test_malformed_rows_are_refused(plant_fmu, tmp_path, reference):
    lines = reference.read_text().splitlines(keepends=True)
    bad = tmp_path / "bad.csv"
    fields = next(csv.reader([lines[3]]))
    fields[-8] = "maybe"  # stabilized
    bad.write_text(lines[0] + ",".join(fields) + "\n")
    with pytest.raises(SweepSpecError, match="malformed outcome"):
        read_finished(bad, small_spec(), plan_runs(small_spec()))


# -- Dask --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def inline_reference(plant_fmu, tmp_path_factory):
    out = tmp_path_factory.mktemp("inline") / "inline.csv"
    sweep_inline(small_spec(), out, plant_fmu)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_dask_gives_the_same_file_for_1_and_2_workers(
    plant_fmu, tmp_path, workers, inline_reference, monkeypatch
):
    from cosim.studies.sweep import DaskExecutor

    # The workers' temporary folder, to see their extracted FMUs.
    worker_tmp = tmp_path / "worker-tmp"
    worker_tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(worker_tmp))
    out = tmp_path / f"w{workers}.csv"
    with DaskExecutor(workers=workers) as executor:
        assert executor.workers == workers
        summary = run_sweep(small_spec(), out, plant_fmu, executor, progress=False)
        # a second sweep on the same workers reuses their instances
        run_sweep(small_spec(seed=9), tmp_path / "again.csv", plant_fmu, executor, progress=False)
        cached = executor.client.run(
            lambda: len(__import__("cosim.studies.sweep.cache").studies.sweep.cache._PLANTS)
        )
        extracted = [p for p in worker_tmp.iterdir() if p.name.startswith("tmp")]
        assert sorted(cached.values()) == [1] * workers  # one instance per worker
        assert len(extracted) == workers  # one extraction per worker
    assert summary.complete and not summary.failed
    assert out.read_bytes() == inline_reference.read_bytes()
    # freed at worker shutdown: the extracted FMUs are gone
    assert [p for p in worker_tmp.iterdir() if p.name.startswith("tmp")] == []


@pytest.mark.slow
def test_a_lost_worker_loses_no_run(plant_fmu, tmp_path, inline_reference):
    from cosim.studies.sweep import DaskExecutor

    out = tmp_path / "lost.csv"
    with DaskExecutor(workers=2) as executor:
        victim = min(executor.client.run(os.getpid).values())
        inner = executor.run

        def run_and_kill(batches, fmu_bytes):
            for i, item in enumerate(inner(batches, fmu_bytes)):
                if i == 2:
                    os.kill(victim, signal.SIGKILL)
                yield item

        executor.run = run_and_kill
        summary = run_sweep(small_spec(), out, plant_fmu, executor, progress=False)
        assert victim not in executor.client.run(os.getpid).values()
    assert summary.complete and not summary.failed
    assert out.read_bytes() == inline_reference.read_bytes()


# -- the command line ----------------------------------------------------------------


def _cli(*args, cwd=ROOT, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "cosim", "sweep", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--grid", "foo=1,2"], "unknown sweep setting 'foo'"),
        (["--grid", "theta2_0="], "empty range"),
        (["--grid", "theta2_0=0:1:0"], "COUNT must be >= 1"),
        (["--grid", "theta2_0=0:x:3"], "'x' is not a number"),
        (["--grid", "theta2_0=1,,2"], "empty value"),
        (["--grid", "theta2_0=1", "--grid", "theta2_0=2"], "given twice"),
        (["--grid", "phi=-1"], "phi must be > 0"),
        (["--controllers", "smc-x"], "unknown controller"),
        (["--param-error-max", "0.2"], "--param-error-max needs --monte-carlo"),
        (["--monte-carlo", "-2"], "must be >= 0"),
        (["--monte-carlo", "3", "--param-error-max", "1.2"], "in [0, 1)"),
        (["--workers", "x"], "not a whole number"),
        (["--t-end", "0.015"], "not a whole number of steps"),
        (["--preset", "nope"], "invalid choice"),
        (["--resume", "--overwrite"], "not allowed with"),
        (["--fmu", "missing.fmu"], "FMU not found"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2_and_nothing_written(
    tmp_path, monkeypatch, capsys, args, needle
):
    from cosim.cli import main

    monkeypatch.chdir(tmp_path)  # relative paths (the default --out) land here
    status = main(["sweep", "--workers", "0", "--no-progress", *args])
    err = capsys.readouterr().err
    assert status == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert needle in err and err.startswith("error: ")
    assert list(tmp_path.iterdir()) == []


def test_cli_refuses_to_resume_another_specification(plant_fmu, tmp_path, reference):
    before = reference.read_bytes()
    r = _cli("--grid", "theta2_0=0.1", "--resume", "--out", str(reference), "--workers", "0")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "cannot resume" in r.stderr
    assert reference.read_bytes() == before
    r = _cli("--grid", "theta2_0=0.1", "--out", str(reference), "--workers", "0")
    assert r.returncode == 2 and "pass --resume" in r.stderr


def test_cli_sweep_in_process(plant_fmu, tmp_path):
    out = tmp_path / "s.csv"
    r = _cli(
        "--grid",
        "theta2_0=0.1:0.2:2",
        "--controllers",
        "smc-sat,smc-ann",
        "--monte-carlo",
        "2",
        "--param-error-max",
        "0.1",
        "--seed",
        "4",
        "--t-end",
        "1",
        "--fmu",
        str(plant_fmu),
        "--workers",
        "0",
        "--out",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    frame = pd.read_csv(out)
    assert list(frame["run"]) == list(range(8))
    assert set(frame["controller"]) == {"smc-sat", "smc-ann"}
    assert "wrote 8 of 8 runs" in r.stdout
    assert "8/8" in r.stderr  # the progress bar's final state


@pytest.mark.slow
def test_cli_sweep_on_an_existing_cluster(plant_fmu, tmp_path):
    from distributed import LocalCluster

    out = tmp_path / "s.csv"
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=":0") as cluster:
        r = _cli(
            "--grid",
            "theta2_0=0.1,0.2",
            "--t-end",
            "1",
            "--fmu",
            str(plant_fmu),
            "--scheduler",
            cluster.scheduler_address,
            "--out",
            str(out),
            "--no-progress",
        )
    assert r.returncode == 0, r.stderr
    assert "Dask cluster at tcp://" in r.stderr
    expected = tmp_path / "inline.csv"
    sweep_inline(SweepSpec(axes=(parse_grid("theta2_0=0.1,0.2"),), t_end=1.0), expected, plant_fmu)
    assert out.read_bytes() == expected.read_bytes()


@pytest.mark.slow
def test_cli_unreachable_scheduler_is_exit_1(plant_fmu, tmp_path, monkeypatch):
    # Port 9 (discard) on the loopback: nothing listens there.  Dask's connect
    # timeout (default 30 s) shortened through its environment configuration.
    monkeypatch.setenv("DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT", "2s")
    r = _cli(
        "--scheduler",
        "tcp://127.0.0.1:9",
        "--fmu",
        str(plant_fmu),
        "--out",
        str(tmp_path / "s.csv"),
        timeout=60,
    )
    assert r.returncode == 1
    assert "cannot use the Dask scheduler at tcp://127.0.0.1:9" in r.stderr


def test_an_infinite_setting_is_written_and_read_back_as_inf(tmp_path):
    """The plant's default tau_max is inf (no limit): the row keeps it, so that the
    row alone rebuilds its scenario and a resume recognises it; NaN stays empty."""
    from cosim.studies.sweep.store import _format, _same_value

    assert _format(math.inf) == "inf" and _format(-math.inf) == "-inf"
    assert _format(math.nan) == "" and _format(None) == ""
    assert _same_value(math.inf, "inf") and not _same_value(math.inf, "")
    assert _same_value(math.nan, "") and not _same_value(0.3, "inf")
    spec = small_spec()
    columns = list(spec.columns())
    run = plan_runs(spec)[0]
    assert run.settings[columns.index("plant.tau_max") - 1] == math.inf
