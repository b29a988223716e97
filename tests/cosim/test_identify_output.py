"""FIT.json and what takes it: run --plant-file, a sweep around the fit, an SSP parameter set."""

from __future__ import annotations

import json
import math
import zipfile

import pytest
from furuta_model import parameter_names
from identify_recordings import TRUE, write_recording

import cosim
from cosim.cli import EXIT_OK, EXIT_USAGE, build_parser, main, scenario_from_args
from cosim.identification import FitFileError, around, plant_axes, read_fit

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def fit_file(tmp_path_factory, native_fmu):
    folder = tmp_path_factory.mktemp("fit")
    write_recording(folder / "rec.csv", torque=True, seed=5, duration=4.0)
    out = folder / "FIT.json"
    assert (
        main(
            [
                "identify",
                "--data",
                str(folder / "rec.csv"),
                "--fix",
                f"m2={TRUE.m2}",
                "--arm-sign",
                "+1",
                "--out",
                str(out),
            ]
        )
        == EXIT_OK
    )
    return out


def test_fit_json_holds_what_the_issue_lists(fit_file):
    fit = json.loads(fit_file.read_text())
    assert set(fit["parameters"]) == set(parameter_names())
    assert fit["parameters"]["tau_max"] is None  # no limit: JSON has no infinity
    assert fit["parameters"]["m2"] == TRUE.m2  # fixed
    fitted = fit["options"]["fit"]
    assert set(fit["standard_errors"]) == set(fitted)
    assert set(fit["correlations"]) == set(fitted)
    for name in fitted:
        assert fit["correlations"][name][name] == pytest.approx(1.0)
        for other in fitted:
            assert -1.0 - 1e-12 <= fit["correlations"][name][other] <= 1.0 + 1e-12
    assert set(fit["initial_state"]) == {"theta1_0", "theta2_0", "omega1_0", "omega2_0"}
    assert set(fit["rms"]) == {"theta1", "theta2"}
    assert fit["options"]["fix"] == {"m2": TRUE.m2} and fit["options"]["arm_sign"] == "+1"
    assert fit_file.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"
    # The terms of the equations follow from the parameters.
    p = fit["parameters"]
    assert fit["terms"]["c"] == pytest.approx(p["m2"] * p["l1"] * p["l2"], rel=1e-15)


def test_read_fit_gives_every_parameter(fit_file):
    values = read_fit(fit_file)
    assert values["tau_max"] == math.inf and values["m2"] == TRUE.m2
    assert set(values) == set(parameter_names())


def test_run_takes_the_fitted_plant_and_plant_overrides_it(fit_file):
    args = build_parser("run").parse_args(
        ["run", "--plant-file", str(fit_file), "--plant", "c1=0.01"]
    )
    plant = scenario_from_args(args).plant
    values = read_fit(fit_file)
    assert plant.l1 == values["l1"] and plant.I2 == values["I2"] and plant.c1 == 0.01


@pytest.mark.parametrize(
    "text, words",
    [
        ("{", "not a JSON file"),
        ('{"format": "other"}', "not a fit"),
        (
            '{"format": "furuta-cosim fit 1", "parameters": {"mass": 1.0}}',
            "unknown plant parameter",
        ),
        ('{"format": "furuta-cosim fit 1", "parameters": {"m2": -1.0}}', "m2"),
    ],
)
def test_a_bad_plant_file_is_one_line_and_exit_2(tmp_path, capsys, text, words):
    bad = tmp_path / "FIT.json"
    bad.write_text(text)
    out = tmp_path / "run.csv"
    assert main(["run", "--plant-file", str(bad), "--out", str(out)]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err
    assert not out.exists()


def test_sweep_around_the_fit(fit_file, tmp_path):
    values = read_fit(fit_file)
    fit = json.loads(fit_file.read_text())
    axes = around(fit_file, ["c1"], k=2.0, count=3)
    se = fit["standard_errors"]["c1"]
    low, high, count = axes[0].partition("=")[2].split(":")
    assert float(low) == pytest.approx(values["c1"] - 2 * se) and count == "3"
    assert float(high) == pytest.approx(values["c1"] + 2 * se)
    rows = cosim.sweep(
        axes, controllers="lqr", plant_file=fit_file, t_end=0.1, preset="demo", workers=0
    )
    assert len(rows) == 3
    assert rows["plant.c1"].tolist() == pytest.approx([float(low), values["c1"], float(high)])
    for name in ("l1", "l2", "I1", "I2", "fc1"):
        assert rows[f"plant.{name}"].tolist() == [values[name]] * 3, name


def test_plant_axes_leave_swept_names_to_the_grid():
    axes = plant_axes({"l1": 0.1, "c1": 0.2, "tau_max": math.inf}, ["plant.c1=0:1:3"])
    assert axes == ["plant.l1=0.1"]


def test_around_refuses_a_parameter_without_standard_error(fit_file):
    with pytest.raises(FitFileError, match="m2 has no standard error"):
        around(fit_file, ["m2"])


def test_ssp_parameter_set_of_the_fit(fit_file, tmp_path, plant_fmu):
    from cosim.system.__main__ import main as system_main

    assert (
        system_main(
            [
                "--dest",
                str(plant_fmu.parent),
                "--plant-file",
                str(fit_file),
                "--out-dir",
                str(tmp_path),
            ]
        )
        == 0
    )
    with zipfile.ZipFile(tmp_path / "FurutaClosedLoop.ssp") as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert 'ParameterSet version="1.0" name="FIT"' in ssd
    values = read_fit(fit_file)
    assert '<ssv:Parameter name="l1">\n' in ssd
    assert f'value="{values["l1"]!r}"' in ssd and f'value="{values["I2"]!r}"' in ssd


def test_cosim_identify_is_the_function_of_the_identification_package():
    import cosim.identification

    assert cosim.identify is cosim.identification.identify


def test_multi_start_in_processes_gives_the_same_fit(tmp_path, native_fmu):
    # Two starts per arm sign (four fits), in this process and in two workers.
    path = tmp_path / "short.csv"
    write_recording(path, torque=True, seed=9, duration=1.5)
    kwargs = {
        "fit": ("l1", "I1"),
        "fix": {"m2": TRUE.m2},
        "starts": 2,
        "seed": 3,
        "horizons": (0.5, 1.0),
    }
    here = cosim.identify(path, workers=1, **kwargs)
    there = cosim.identify(path, workers=2, **kwargs)
    assert there["parameters"] == here["parameters"]
    assert there["arm_sign"] == here["arm_sign"] and here["arm_sign"]["chosen"] == 1
    assert here["options"]["starts"] == 2 and set(here["arm_sign"]["cost"]) == {"+1", "-1"}


def test_sweep_command_takes_the_plant_file(fit_file, tmp_path):
    import pandas as pd

    out = tmp_path / "sweep.csv"
    assert (
        main(
            [
                "sweep",
                "--plant-file",
                str(fit_file),
                "--grid",
                "plant.c1=0.001,0.002",
                "--controllers",
                "lqr",
                "--t-end",
                "0.1",
                "--workers",
                "0",
                "--no-progress",
                "--out",
                str(out),
            ]
        )
        == EXIT_OK
    )
    rows = pd.read_csv(out)
    values = read_fit(fit_file)
    assert rows["plant.c1"].tolist() == [0.001, 0.002]
    assert rows["plant.I1"].tolist() == [values["I1"]] * 2
    assert rows["plant.l2"].tolist() == [values["l2"]] * 2


def test_figure_and_fit_cannot_be_one_file(tmp_path, capsys):
    data = tmp_path / "rec.csv"
    write_recording(data, torque=True, duration=1.0)
    out = tmp_path / "FIT.json"
    assert (
        main(["identify", "--data", str(data), "--out", str(out), "--figure", str(out)])
        == EXIT_USAGE
    )
    assert "same file" in capsys.readouterr().err and not out.exists()


def test_a_fit_that_converged_says_so(fit_file):
    assert json.loads(fit_file.read_text())["converged"] is True


def test_a_fit_stopped_at_its_limit_says_so(tmp_path, native_fmu):
    from cosim.identification.fit import FitOptions, Problem
    from cosim.identification.recording import read_recording
    from cosim.identification.simulate import Simulator

    write_recording(tmp_path / "rec.csv", torque=True, duration=1.0)
    rec = read_recording(tmp_path / "rec.csv")
    with Simulator(native_fmu) as sim:
        problem = Problem(sim, rec, FitOptions(start={"l1": 0.08}), 1)
        problem.solve(problem.z0, len(rec), max_nfev=1)
        assert problem.converged is False
        problem.solve(problem.z0, len(rec))
        assert problem.converged is True
