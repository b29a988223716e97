"""The Python API (``cosim.make_scenario``, ``simulate``, ``sweep``, ``compute_metrics``)
and the examples.

Oracles: the command line.  A run or a sweep through the API must give what
``python -m cosim run`` / ``sweep`` write for the same specification, byte for
byte once written the same way; the examples run end to end on small sizes.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from pandas.testing import assert_frame_equal

import cosim

ROOT = Path(__file__).resolve().parents[2]


def _python(code: str, cwd):
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def test_import_cosim_is_cheap_and_names_are_public(tmp_path):
    p = _python(
        "import sys, cosim; print(sorted(m for m in ('pandas', 'numpy', 'fmpy', "
        "'scipy', 'matplotlib', 'dask', 'cosim.config') if m in sys.modules)); "
        "print(callable(cosim.simulate), callable(cosim.sweep), "
        "callable(cosim.make_scenario), callable(cosim.compute_metrics))",
        tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines() == ["[]", "True True True True"]
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        cosim.nope  # noqa: B018


def test_simulate_uses_the_project_fmu_from_any_directory(plant_fmu, tmp_path):
    # another working directory, no fmu argument: the default plant, build/native/FurutaPendulum.fmu
    code = (
        "import cosim\n"
        "from cosim.results import write_csv\n"
        "s = cosim.make_scenario('demo', controller='lqr', t_end=2.0, theta2_0=0.15)\n"
        "r = cosim.simulate(s)\n"
        "write_csv(r.frame, 'api.csv'); print(r.diverged_at, repr(r.reason))\n"
    )
    p = _python(code, tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "None ''"
    cli = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim",
            "run",
            "--controller",
            "lqr",
            "--t-end",
            "2",
            "--theta2-0",
            "0.15",
            "--fmu",
            str(plant_fmu),
            "--out",
            str(tmp_path / "cli.csv"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert cli.returncode == 0, cli.stderr
    assert (tmp_path / "api.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()


def test_simulate_result_of_a_diverged_run(plant_fmu):
    r = cosim.simulate(cosim.make_scenario("paper", controller="smc-sat"), plant_fmu)
    assert r.diverged_at is not None and "theta2" in r.reason
    assert list(r.frame.columns) == [
        "time",
        "theta1",
        "theta2",
        "omega1",
        "omega2",
        "tau",
        "s",
        "d_hat",
        "kappa",
    ]
    assert r.frame["time"].iloc[-1] == r.diverged_at
    m = cosim.compute_metrics(r.frame, diverged=True)
    assert m["settling_theta1"] is m["settling_theta2"] is None and m["int_tau2"] > 0


def test_missing_fmu_is_a_clear_error(monkeypatch, tmp_path):
    import cosim.data

    monkeypatch.setattr(cosim.data, "ROOTS", (tmp_path / "build",))
    with pytest.raises(cosim.FmuNotBuiltError, match="plant FMU not found: .*make fmu"):
        cosim.simulate(cosim.make_scenario("demo"))
    with pytest.raises(cosim.FmuNotBuiltError, match="make fmu"):
        cosim.sweep(["theta2_0=0.1,0.2"], controllers="lqr")
    with pytest.raises(TypeError, match="cosim Scenario"):
        cosim.simulate({"theta2_0": 0.2})


def test_sweep_rows_equal_the_command_line_rows(plant_fmu, tmp_path):
    frame = cosim.sweep(
        ["theta2_0=0.1,0.25", "lambda_u=2,3"], controllers="smc-sat,smc-ann", t_end=1.0
    )
    out = tmp_path / "cli.csv"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim",
            "sweep",
            "--grid",
            "theta2_0=0.1,0.25",
            "--grid",
            "lambda_u=2,3",
            "--controllers",
            "smc-sat,smc-ann",
            "--t-end",
            "1",
            "--workers",
            "0",
            "--no-progress",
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
    assert_frame_equal(frame, pd.read_csv(out))
    assert len(frame) == 8


def test_sweep_refuses_a_bad_specification_before_running():
    from cosim.studies.sweep import SweepSpecError

    with pytest.raises(SweepSpecError, match="unknown sweep setting 'foo'"):
        cosim.sweep(["foo=1,2"])
    with pytest.raises(SweepSpecError, match="needs --monte-carlo"):
        cosim.sweep(param_error_max=0.2)
    with pytest.raises(SweepSpecError, match="not a parameter of smc-sat"):
        cosim.sweep(
            {"theta2_0": [0.1]}, controllers=["smc-sat", "lqr"], controller_params={"q_theta2": 20}
        )


def _example(name, *args, cwd):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, str(ROOT / "examples" / name), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_example_run_and_plot(plant_fmu, tmp_path):
    out = tmp_path / "run.png"
    p = _example("run_and_plot.py", "--out", str(out), "--t-end", "3", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert out.stat().st_size > 10_000 and out.read_bytes()[:4] == b"\x89PNG"
    assert "lqr: settling theta2 0.74 s" in p.stdout


def test_example_sweep_over_a_gain(plant_fmu, tmp_path):
    out = tmp_path / "sweep.png"
    p = _example(
        "sweep_gain.py",
        "--out",
        str(out),
        "--points",
        "2",
        "--samples",
        "2",
        "--t-end",
        "4",
        "--workers",
        "0",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert out.stat().st_size > 10_000 and out.read_bytes()[:4] == b"\x89PNG"
    table = p.stdout.splitlines()
    assert table[0].split() == ["controller", "smc-ann", "smc-sat"]
    assert [ln.split()[0] for ln in table[2:4]] == ["1.0", "5.0"]


def test_the_readme_example_runs(plant_fmu, tmp_path):
    """The Python API page's block (docs/usage/api.md), on a smaller sweep (2 values,
    2 samples, 2 s)."""
    text = (ROOT / "docs" / "usage" / "api.md").read_text(encoding="utf-8")
    start = text.index("# Python API")
    block = text[text.index("```python\n", start) + len("```python\n") :]
    block = block[: block.index("```\n")]
    small = (
        block.replace('"lambda_u=1:5:9"', '"lambda_u=1:5:2"')
        .replace("monte_carlo=20", "monte_carlo=2")
        .replace("seed=1\n)", "seed=1, t_end=2.0\n)")
    )
    assert (
        small.count("lambda_u=1:5:2") == 1 and "monte_carlo=2," in small and "t_end=2.0" in small
    )  # the sizes were found, so the test runs the README's code
    (tmp_path / "example.py").write_text(small)
    p = subprocess.run(
        [sys.executable, "example.py"], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[0] == "None "
    assert "smc-ann" in p.stdout and "smc-sat" in p.stdout
