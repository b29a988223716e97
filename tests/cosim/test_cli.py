"""``python -m cosim``: outputs, exit statuses and refusals of bad input.

Each case runs the command in a subprocess, in ``tmp_path``, as a user would.
"""

from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest
from contract import SMC_COLUMNS as COLUMNS


def cosim(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "cosim", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_run_writes_quoted_header_and_one_row_per_point(plant_fmu, tmp_path):
    out = tmp_path / "r.csv"
    p = cosim("run", "--t-end", "1", "--fmu", plant_fmu, "--out", out, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    header = out.read_text().splitlines()[0]
    assert header == ",".join(f'"{c}"' for c in COLUMNS)
    frame = pd.read_csv(out)
    assert list(frame.columns) == list(COLUMNS)
    assert len(frame) == 101
    assert frame["time"].iloc[-1] == 1.0
    assert not frame.isna().any().any()


def test_default_output_is_results_controller_csv(plant_fmu, tmp_path):
    p = cosim("run", "--controller", "smc-sat", "--t-end", "0.5", "--fmu", plant_fmu, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert len(pd.read_csv(tmp_path / "results" / "smc-sat.csv")) == 51


def test_paper_preset_diverges_with_exit_3_and_keeps_the_csv(plant_fmu, tmp_path):
    out = tmp_path / "paper.csv"
    p = cosim("run", "--preset", "paper", "--fmu", plant_fmu, "--out", out, cwd=tmp_path)
    assert p.returncode == 3, p.stderr
    assert "diverged at t = " in p.stderr
    assert "Traceback" not in p.stderr
    frame = pd.read_csv(out)
    last = frame.iloc[-1]
    assert last[["tau", "s", "d_hat", "kappa"]].isna().all()
    assert abs(last["theta2"]) > 3.14159 / 2
    assert not frame.iloc[:-1].isna().any().any()
    assert last["time"] <= 0.1 + 1e-12  # README: every variant diverges within 0.1 s


def test_explicit_flags_override_the_preset(tmp_path):
    """--preset paper --theta2-0 0.2 --lambda-u 3 is the demo scenario."""
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert (
        cosim("run", "--backend", "python", "--t-end", "1", "--out", a, cwd=tmp_path).returncode
        == 0
    )
    assert (
        cosim(
            "run",
            "--backend",
            "python",
            "--t-end",
            "1",
            "--preset",
            "paper",
            "--theta2-0",
            "0.2",
            "--lambda-u",
            "3",
            "--out",
            b,
            cwd=tmp_path,
        ).returncode
        == 0
    )
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize(
    "args,needle",
    [
        (["run", "--no-such-flag"], "unrecognized"),
        (["run", "--controller", "pid"], "--controller"),
        (["run", "--plant", "m2=-1"], "m2"),
        (["run", "--plant", "m1=2"], "m1"),
        (["run", "--plant", "m2"], "NAME=VALUE"),
        (["run", "--plant", "c1=abc"], "c1"),
        (["run", "--t-end", "0"], "t_end"),
        (["run", "--t-end", "0.015"], "whole number"),
        (["run", "--step", "-0.01"], "step"),
        (["run", "--phi", "0"], "phi"),
        (["run", "--eta", "-1"], "eta"),
        (["run", "--theta2-0", "nan"], "theta2"),
        (["run", "--param-error", "-1"], "param_error"),
        (["run", "--fmu", "missing.fmu"], "FMU not found"),
        (["run", "--backend", "python", "--out", "."], "folder"),
        (["compare", "--controller", "smc-ann"], "unrecognized"),
        (["run", "--backend", "python", "--t-end", "2", "--step", "1e-7"], "at most"),
        (["run", "--backend", "python", "--out", "/proc/no/x.csv"], "cannot write"),
        ([], "required"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, args, needle):
    p = cosim(*args, cwd=tmp_path)
    assert p.returncode == 2, (p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert needle in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_broken_fmu_is_exit_1(tmp_path):
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"not a zip")
    p = cosim("run", "--fmu", bad, "--out", tmp_path / "r.csv", cwd=tmp_path)
    assert p.returncode == 1, p.stderr
    assert "Traceback" not in p.stderr
    assert not (tmp_path / "r.csv").exists()


@pytest.mark.slow
def test_compare_writes_three_csvs_a_plot_and_a_table(plant_fmu, tmp_path):
    p = cosim(
        "compare", "--t-end", "2", "--fmu", plant_fmu, "--out-dir", tmp_path / "res", cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr
    for name in ("smc-sgn", "smc-sat", "smc-ann"):
        assert len(pd.read_csv(tmp_path / "res" / f"{name}.csv")) == 201
        assert name in p.stdout
    assert (tmp_path / "res" / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "settling" in p.stdout


def test_output_over_a_link_or_device_is_refused(tmp_path):
    """The atomic rename would replace the link (or /dev/null) by a regular file."""
    target = tmp_path / "target.csv"
    target.write_text("keep")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    p = cosim("run", "--backend", "python", "--t-end", "0.1", "--out", link, cwd=tmp_path)
    assert p.returncode == 2 and "not a regular file" in p.stderr
    assert link.is_symlink() and target.read_text() == "keep"
    p = cosim("run", "--backend", "python", "--t-end", "0.1", "--out", "/dev/null", cwd=tmp_path)
    assert p.returncode == 2 and "not a regular file" in p.stderr


def test_run_imports_no_pandas_plotting_dask_or_scipy(plant_fmu, tmp_path):
    """``run``'s start-up: only what a run needs is imported (the CSV needs no pandas)."""
    heavy = ("pandas", "matplotlib", "dask", "distributed", "scipy", "cosim.studies")
    code = (
        "import sys; from cosim.cli import main; "
        f"status = main(['run', '--t-end', '0.01', '--fmu', {str(plant_fmu)!r}, "
        f"'--out', {str(tmp_path / 'r.csv')!r}]); "
        f"print(status, sorted(m for m in {heavy!r} if m in sys.modules))"
    )
    p = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["0", "[]"]
    assert len(pd.read_csv(tmp_path / "r.csv")) == 2


def test_the_installed_command_finds_the_project_fmu_from_any_folder(plant_fmu, tmp_path):
    """``furuta-cosim run`` without --fmu, started outside the project, runs the project's
    FMU (found beside the installed package, as cosim.simulate() finds it)."""
    from pathlib import Path

    command = Path(sys.executable).with_name("furuta-cosim")
    assert command.is_file(), f"{command}: the console script of pyproject.toml"
    p = subprocess.run(
        [str(command), "run", "--t-end", "0.2", "--out", "r.csv"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert len(pd.read_csv(tmp_path / "r.csv")) == 21


# -- --controller-param help: the values this command line runs with ---------------------------


def _help_lines(p) -> dict:
    """``{parameter: (value, default)}`` of each controller block of ``--controller-param help``."""
    out, current = {}, None
    for line in p.stdout.splitlines():
        if line.startswith("parameters of controller "):
            current = out.setdefault(line.split()[3], {})
        elif line.startswith("  "):
            words = line.split()
            assert words[1] == "value" and words[3] == "default", line
            current[words[0]] = (words[2], words[4])  # as printed (repr)
    return out


def test_parameter_help_shows_the_value_of_the_preset_beside_the_default(tmp_path):
    # lambda_u: 3 in the demo preset (the default one), 1 in the paper (paper.DEMO_GAINS)
    p = cosim("run", "--controller-param", "help", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "preset demo" in p.stdout.splitlines()[0]
    assert _help_lines(p)["smc-ann"]["lambda_u"] == ("3.0", "1.0")
    p = cosim(
        "run",
        "--preset",
        "paper",
        "--controller",
        "smc-sat",
        "--controller-param",
        "help",
        cwd=tmp_path,
    )
    assert _help_lines(p)["smc-sat"]["lambda_u"] == ("1.0", "1.0")
    # a flag and another --controller-param setting count too
    p = cosim(
        "run",
        "--lambda-u",
        "2.5",
        "--controller-param",
        "phi=0.3",
        "--controller-param",
        "help",
        cwd=tmp_path,
    )
    lines = _help_lines(p)["smc-ann"]
    assert lines["lambda_u"] == ("2.5", "1.0") and lines["phi"] == ("0.3", "0.4")
    # compare: each listed controller with the values compare runs it with
    p = cosim("compare", "--controllers", "smc-sat,lqr", "--controller-param", "help", cwd=tmp_path)
    blocks = _help_lines(p)
    assert blocks["smc-sat"]["lambda_u"] == ("3.0", "1.0")
    assert blocks["lqr"]["q_theta2"] == ("10.0", "10.0")
    # the swing-up preset's controller
    p = cosim("run", "--preset", "swingup", "--controller-param", "help", cwd=tmp_path)
    assert list(_help_lines(p)) == ["swingup"]
    assert list(tmp_path.iterdir()) == []


# -- run --system refuses what it does not apply -------------------------------------------------

#: A valid value of every flag of run that is not one of run --system's own.
_SCENARIO_FLAG_VALUES = {
    "--preset": "demo",
    "--controller": "smc-sat",
    "--controller-param": "phi=0.3",
    "--theta1-0": "0.1",
    "--theta2-0": "0.1",
    "--omega1-0": "0.1",
    "--omega2-0": "0.1",
    "--theta1-ref": "0.1",
    "--param-error": "0.1",
    "--alpha-a": "0.2",
    "--alpha-u": "2",
    "--lambda-a": "0.2",
    "--lambda-u": "2",
    "--phi": "0.3",
    "--psi": "0.3",
    "--zeta": "0.2",
    "--delta": "0.6",
    "--eta": "100",
    "--t-end": "1",
    "--step": "0.02",
    "--plant": "m2=0.5",
    "--encoder-counts": "2048",
    "--noise-std": "0.001",
    "--rate-filter": "0.01",
    "--noise-seed": "1",
    "--fmu": "build/FurutaPendulum.fmu",
    "--backend": "python",
    "--catch": "smc-sat",
    "--interface": "model-exchange",
    "--rtol": "1e-8",
    "--plant-file": "FIT.json",
}


def test_run_system_refuses_every_flag_it_does_not_apply(tmp_path, capsys):
    from cosim.cli import SYSTEM_FLAGS, main
    from cosim.cli.parser import build_parser, subcommands

    run = subcommands(build_parser("run"))["run"]
    flags = {
        a.option_strings[0]
        for a in run._actions
        if a.option_strings and a.dest not in (*SYSTEM_FLAGS, "help")
    }
    assert flags == set(_SCENARIO_FLAG_VALUES)  # a new flag of run must be listed here
    ssp = tmp_path / "system.ssp"
    ssp.write_bytes(b"")  # never read: the flags are refused first
    for flag, value in _SCENARIO_FLAG_VALUES.items():
        assert (
            main(["run", "--system", str(ssp), flag, value, "--out", str(tmp_path / "x.csv")]) == 2
        ), flag
        err = capsys.readouterr().err.strip().splitlines()
        assert err == [
            f"error: --system takes its scenario from the system file; {flag} does not apply"
        ], flag
    assert sorted(p.name for p in tmp_path.iterdir()) == ["system.ssp"]


def test_system_without_its_file_is_one_line_and_writes_nothing(tmp_path, capsys):
    from cosim.cli import main

    missing = tmp_path / "missing.ssp"
    for argv in (["system", str(missing)], ["run", "--system", str(missing)]):
        assert main([*argv, "--out", str(tmp_path / "x.csv")]) == 2, argv
        assert capsys.readouterr().err.strip().splitlines() == [
            f"error: system file not found: {missing}"
        ], argv
    assert list(tmp_path.iterdir()) == []


def test_the_preset_default_is_demo_without_system(tmp_path):
    from cosim.cli import scenario_from_args
    from cosim.cli.parser import build_parser
    from cosim.config import make_scenario

    args = build_parser("run").parse_args(["run"])
    assert args.preset is None
    assert scenario_from_args(args) == make_scenario("demo")


# -- help texts -----------------------------------------------------------------------------------


def test_help_is_plain_text_and_names_its_command(tmp_path):
    from cosim.cli.parser import build_parser, subcommands

    for args in ([], *([name] for name in subcommands(build_parser()))):
        p = cosim(*args, "--help", cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        assert "`" not in p.stdout, args  # no RST or Markdown markup
        assert p.stdout.startswith(f"usage: python -m cosim {' '.join(args)}".rstrip()), args
    p = subprocess.run(
        [sys.executable, "-m", "cosim.system", "--help"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("usage: python -m cosim.system ") and "`" not in p.stdout
