"""The FMI cross-check bundle (fmu_src.packaging.crosscheck): layout, file conventions, verdict.

Oracles: the FMI Cross-Check Rules 4.1 (folder layout, file names, the four
``_ref.opt`` elements, the CSV rules of Appendix B) written out here by hand;
fmpy's own readers (``read_ref_opt_file``); the Richardson estimate of the RK4
truncation error, computed with the model package at half the FMU's substep,
which the deviation FMU - reference must match if the reference is an
independent, much more accurate solution; and the model package fed exactly
what fmpy applied, which must reproduce the FMU bit for bit.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pandas as pd
import pytest
from furuta_model import PendulumParameters, advance
from numpy.testing import assert_allclose, assert_array_equal

from cosim.results import write_csv
from fmu_src.packaging import crosscheck as xc
from fmu_src.packaging.crosscheck import bundle as xc_bundle

pytestmark = pytest.mark.slow  # each bundle build runs the FMU twice and solve_ivp once

OUTPUTS = ("theta1", "theta2", "omega1", "omega2")
# Appendix B: numbers unquoted, as C floating point literals without suffix.
PLAIN_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")

# fmpy interpolates linearly between two equal samples, w0 v + (1 - w0) v,
# which can be one ulp of 0.01 N.m (1.7e-18) off v; a few ulp are allowed.
TORQUE_ULP_TOLERANCE = 4 * np.spacing(0.01)
# RK4 is 4th order: halving its step divides the error by 16, so
# e(h) ~ 16/15 (x_h - x_(h/2)).  The estimate neglects the 5th-order term and
# the reference's own 1e-9 error; measured ratio 0.96, so 20 % either way.
RICHARDSON_RATIO = (0.8, 1.25)
# Removing the estimated truncation error must bring the FMU much closer to an
# accurate reference (measured: 20 times closer); a reference computed with the
# FMU's own method would not move this way.
RICHARDSON_GAIN = 5.0
# Clearly above rounding (1e-12 of the range: what the FMU's own output would
# show) and clearly below the measured 1.3e-5..6.8e-5 of the range.
MIN_RELATIVE_DEVIATION = 1e-7


@pytest.fixture(scope="module")
def built(plant_fmu, tmp_path_factory):
    """(out, verdict) of one bundle built from build/FurutaPendulum.fmu."""
    out = tmp_path_factory.mktemp("cross-check")
    return out, xc.build_bundle(plant_fmu, out)


@pytest.fixture(scope="module")
def bundle(built) -> Path:
    return built[1].model_dir


def _generation_tool(fmu: Path) -> tuple[str, str]:
    with zipfile.ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    tool, version = root.get("generationTool").rsplit(" ", 1)
    return tool, version


def _copy_bundle(bundle: Path, dest_root: Path) -> Path:
    """Copy the bundle into ``dest_root`` keeping the fmus/... layout; return its folder."""
    relative = Path(*bundle.parts[-7:])
    target = dest_root / relative
    shutil.copytree(bundle, target)
    return target


def test_layout_of_the_rules(built, plant_fmu):
    from fmpy import platform

    out, verdict = built
    tool, version = _generation_tool(plant_fmu)
    assert (tool, version) == ("PythonFMU", "0.7.0")
    expected = out / "fmus" / "2.0" / "cs" / platform / tool / version / "FurutaPendulum"
    assert verdict.model_dir == expected
    assert sorted(p.name for p in expected.iterdir()) == sorted(
        [
            "FurutaPendulum.fmu",
            "FurutaPendulum_in.csv",
            "FurutaPendulum_ref.csv",
            "FurutaPendulum_ref.opt",
            "README.md",
        ]
    )
    assert (expected / "FurutaPendulum.fmu").read_bytes() == plant_fmu.read_bytes()
    # Nothing else under out: the staging folder is gone.
    assert sorted(p.name for p in out.iterdir()) == ["fmus"]


@pytest.mark.parametrize(
    "name, columns",
    [("FurutaPendulum_in.csv", ("tau",)), ("FurutaPendulum_ref.csv", (*OUTPUTS, "tau_applied"))],
)
def test_csv_conventions(bundle, name, columns):
    path = bundle / name
    assert path.stat().st_size < 1_000_000
    lines = path.read_text(encoding="utf-8").split("\n")
    assert lines[-1] == "" and all(lines[:-1]), "one row per line, newline-terminated"
    assert lines[0] == ",".join(f'"{c}"' for c in ("time", *columns))
    rows = [line.split(",") for line in lines[1:-1]]
    for i, cells in enumerate(rows, start=2):
        assert len(cells) == len(columns) + 1, f"line {i}"
        assert all(PLAIN_NUMBER.fullmatch(c) for c in cells), f"line {i}: {cells}"
    times = np.array([float(cells[0]) for cells in rows])
    assert np.all(np.diff(times) >= 0), "time monotonically increasing"
    assert (times[0], times[-1]) == (0.0, 10.0)
    assert xc.check_csv_conventions(path, columns) == []


def test_reference_is_sampled_at_every_communication_point(bundle):
    ref = pd.read_csv(bundle / "FurutaPendulum_ref.csv")
    assert list(ref.columns) == ["time", *OUTPUTS, "tau_applied"]
    assert_allclose(ref["time"], np.arange(1001) * 0.01, rtol=0, atol=1e-12)
    assert_allclose(ref.iloc[0][list(OUTPUTS)], [0.0, 0.4, 0.0, 0.0], rtol=0, atol=0)


def test_csv_checker_catches_violations(bundle, tmp_path):
    good = (bundle / "FurutaPendulum_in.csv").read_text()
    cases = {
        "unquoted header": good.replace('"time","tau"', "time,tau"),
        "quoted number": good.replace("\n1.0,0.01\n", '\n1.0,"0.01"\n'),
        "trailing separator": good.replace("\n1.0,0.01\n", "\n1.0,0.01,\n"),
        "time decreasing": good.replace("\n3.0,0.01\n", "\n0.5,0.01\n"),
        "wrong name": good.replace('"tau"', '"torque"'),
    }
    for what, text in cases.items():
        path = tmp_path / "FurutaPendulum_in.csv"
        path.write_text(text)
        assert xc.check_csv_conventions(path, ("tau",)), what


def test_opt_file(bundle):
    from fmpy.util import read_ref_opt_file

    path = bundle / "FurutaPendulum_ref.opt"
    assert path.read_text().splitlines() == [
        "StartTime, 0.0",
        "StopTime, 10.0",
        "StepSize, 0.01",
        "RelTol, 1e-10",
    ]
    assert read_ref_opt_file(str(path)) == {
        "StartTime": 0.0,
        "StopTime": 10.0,
        "StepSize": 0.01,
        "RelTol": 1e-10,
    }


def test_input_is_a_staircase_with_jumps_on_the_grid(bundle):
    table = pd.read_csv(bundle / "FurutaPendulum_in.csv")
    t, tau = table["time"].to_numpy(), table["tau"].to_numpy()
    jumps = t[1:][np.diff(t) == 0]
    assert_array_equal(jumps, [1.0, 3.0, 5.0, 7.0, 9.0])
    assert np.all(np.abs(tau) <= 0.01)
    # Between two rows with different times the torque is constant, so linear
    # interpolation and any hold give the same value.
    segment = np.diff(t) > 0
    assert_array_equal(tau[1:][segment], tau[:-1][segment])


def test_fmpy_feeds_the_fmu_the_held_staircase(bundle):
    """What fmpy applies over [t_k, t_k+1): the staircase, up to an ulp, and k h steps."""
    result = xc.simulate_bundle(bundle, "opt", extra_outputs=("tau",))
    applied = result["tau"][1:]  # tau recorded at t_k+1 is the one set at t_k
    assert_allclose(applied, xc.held_torques(), rtol=0, atol=TORQUE_ULP_TOLERANCE)
    # Fed exactly those torques and fmpy's step sizes t_k+1 - t_k, the model
    # package runs the FMU's very code in this interpreter: the same bits.
    p = PendulumParameters()
    x = (0.0, 0.4, 0.0, 0.0)
    states = [x]
    t = result["time"]
    for k, tau in enumerate(applied):
        x = advance(x, float(tau), p, float(t[k + 1] - t[k]))
        states.append(x)
    fmu = np.stack([result[n] for n in OUTPUTS], axis=1)
    assert_array_equal(fmu, np.array(states))


def test_the_fmpy_cross_check_way_runs_on_the_same_grid(bundle):
    """fmpy.cross_check passes no output_interval: DefaultExperiment's 0.01 s is used."""
    result = xc.simulate_bundle(bundle, "fmpy.cross_check")
    assert_allclose(result["time"], np.arange(1001) * 0.01, rtol=0, atol=1e-12)


def test_reference_is_independent_and_more_accurate_than_the_fmu(bundle):
    ref = pd.read_csv(bundle / "FurutaPendulum_ref.csv")[list(OUTPUTS)].to_numpy()
    result = xc.simulate_bundle(bundle, "opt")
    fmu = np.stack([result[n] for n in OUTPUTS], axis=1)
    span = np.ptp(ref, axis=0)
    deviation = np.max(np.abs(fmu - ref), axis=0)
    assert np.all(deviation > MIN_RELATIVE_DEVIATION * span), deviation / span
    assert np.all(deviation <= xc.MAX_RELATIVE_DEVIATION * span), deviation / span

    p = PendulumParameters()
    coarse = fine = (0.0, 0.4, 0.0, 0.0)
    rk4, rk4_half = [coarse], [fine]
    for tau in xc.held_torques():
        coarse = advance(coarse, float(tau), p, 0.01)
        fine = advance(fine, float(tau), p, 0.01, max_substep=0.0025)
        rk4.append(coarse)
        rk4_half.append(fine)
    error = 16.0 / 15.0 * (np.array(rk4) - np.array(rk4_half))
    ratio = deviation / np.max(np.abs(error), axis=0)
    assert np.all((RICHARDSON_RATIO[0] <= ratio) & (ratio <= RICHARDSON_RATIO[1])), ratio
    corrected = np.max(np.abs(fmu - error - ref), axis=0)
    assert np.all(corrected * RICHARDSON_GAIN <= deviation), corrected / deviation


def test_verdict_passes(built, capsys):
    _, verdict = built
    assert verdict.passed, verdict.summary()
    assert [r.outlier_fraction for r in verdict.runs] == [0.0, 0.0]
    assert set(verdict.runs[0].max_deviation) == {*OUTPUTS, "tau_applied"}
    # the applied torque is the held input itself (no limit at the defaults), as fmpy
    # applies it: up to an ulp (test_fmpy_feeds_the_fmu_the_held_staircase)
    assert verdict.runs[0].max_deviation["tau_applied"] <= TORQUE_ULP_TOLERANCE
    assert xc.main(["--check", str(verdict.model_dir)]) == xc.EXIT_PASS
    out = capsys.readouterr().out
    assert "PASSED" in out and "validate_result outliers 0.0 %" in out


def test_fmpys_own_cross_check_tools_accept_the_bundle(built, tmp_path):
    """A second opinion: fmpy's cross-check scripts, run as a vendor would run them."""
    out, _ = built
    report = tmp_path / "report.html"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "fmpy.cross_check",
            "--fmus_dir",
            str(out / "fmus"),
            "--simulate",
            "--report",
            str(report),
        ],
        cwd=tmp_path,
        check=True,
        capture_output=True,
        timeout=120,
    )
    cells = re.findall(r'class="label (label-[a-z]+)">([^<]*)<', report.read_text())
    # Model description, _ref.opt, _in.csv, _ref.csv, simulation, result.
    # fmpy marks a reference of more than 1000 rows yellow (1001 here: every
    # communication point of 10 s at 0.01 s); the result must be green 100 %.
    labels = [label for label, _ in cells]
    assert labels == [
        "label-success",
        "label-success",
        "label-success",
        "label-warning",
        "label-success",
        "label-success",
    ], cells
    assert cells[-1][1] == "100 %"
    vendor = subprocess.run(
        [sys.executable, "-m", "fmpy.cross_check.validate_vendor_repo", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert vendor.returncode == 0 and "0 problems found" in vendor.stdout, vendor.stdout


def _corrupt_theta2(model_dir: Path, offset: float) -> None:
    path = model_dir / "FurutaPendulum_ref.csv"
    ref = pd.read_csv(path)
    ref["theta2"] += offset
    write_csv(ref, path)


def test_grossly_corrupted_reference_fails_loudly(bundle, tmp_path, capsys):
    copy = _copy_bundle(bundle, tmp_path)
    ref = pd.read_csv(copy / "FurutaPendulum_ref.csv")
    _corrupt_theta2(copy, offset=float(np.ptp(ref["theta2"])))
    verdict = xc.check_bundle(copy)
    assert not verdict.passed
    assert any("validate_result" in p and "(theta2)" in p for p in verdict.problems)
    assert xc.main(["--check", str(copy)]) == xc.EXIT_FAIL
    err = capsys.readouterr().err
    assert "FAIL: " in err and "theta2" in err and "FAILED" in err


def test_small_corruption_passes_validate_result_but_not_the_accuracy_bound(bundle, tmp_path):
    """0.01 rad is inside fmpy's 10 %-of-range band; the project's bound catches it."""
    copy = _copy_bundle(bundle, tmp_path)
    _corrupt_theta2(copy, offset=0.01)
    verdict = xc.check_bundle(copy)
    assert [r.outlier_fraction for r in verdict.runs] == [0.0, 0.0]
    assert not verdict.passed
    assert len(verdict.problems) == 1 and "theta2 deviates" in verdict.problems[0]


def test_missing_file_fails(bundle, tmp_path):
    copy = _copy_bundle(bundle, tmp_path)
    (copy / "FurutaPendulum_ref.opt").unlink()
    verdict = xc.check_bundle(copy)
    assert any("FurutaPendulum_ref.opt" in p for p in verdict.problems)


def test_a_failing_build_leaves_no_bundle(plant_fmu, bundle, tmp_path, monkeypatch, capsys):
    """A failing bundle is not installed, and an older one at the destination is removed."""
    out = tmp_path / "out"
    old = _copy_bundle(bundle, out)
    good_reference = xc.reference_solution

    def shifted(*args, **kwargs):
        frame = good_reference(*args, **kwargs)
        frame["theta2"] += 1.0
        return frame

    monkeypatch.setattr(xc_bundle, "reference_solution", shifted)
    assert xc.main(["--fmu", str(plant_fmu), "--out", str(out)]) == xc.EXIT_FAIL
    assert not old.exists()
    assert [p.name for p in out.rglob("*") if p.is_file()] == []
    assert "FAILED" in capsys.readouterr().err


def test_the_command_checks_the_bundle(bundle):
    """``python -m fmu_src.packaging.crosscheck --check``: the command of the README."""
    module = "fmu_src.packaging.crosscheck"
    r = subprocess.run(
        [sys.executable, "-m", module, "--check", str(bundle)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == xc.EXIT_PASS, r.stderr
    assert f"cross-check bundle PASSED: {bundle}" in r.stdout
    bad = subprocess.run(
        [sys.executable, "-m", module, "--bogus"], capture_output=True, text=True, timeout=300
    )
    assert bad.returncode == xc.EXIT_USAGE
    assert bad.stderr.strip().splitlines() == [
        "error: python -m fmu_src.packaging.crosscheck: unrecognized arguments: --bogus"
    ]


def test_cli_errors_are_one_line(tmp_path, capsys):
    assert xc.main(["--bogus"]) == xc.EXIT_USAGE
    assert xc.main(["--check", str(tmp_path / "nowhere")]) == xc.EXIT_USAGE
    assert xc.main(["--fmu", str(tmp_path / "none.fmu"), "--out", str(tmp_path)]) == xc.EXIT_FAIL
    lines = capsys.readouterr().err.strip().split("\n")
    assert len(lines) == 3 and all(line.startswith("error: ") for line in lines), lines
    assert "FMU not found" in lines[2]


@pytest.mark.parametrize(
    "steps, message",
    [
        (((0.0, 0.0), (1.005, 0.01)), "not a communication point"),
        (((0.5, 0.0),), "must start at StartTime"),
        (((0.0, 0.0), (3.0, 0.01), (2.0, 0.0)), "increasing"),
        (((0.0, float("nan")),), "not finite"),
    ],
)
def test_staircase_is_validated(steps, message):
    with pytest.raises(xc.BundleError, match=message):
        xc.held_torques(steps)
