"""``python -m cosim sweep`` as a user runs it: exit statuses, signals, output files.

README: exit status 0 done, 1 some runs failed (the finished rows are kept),
2 bad specification, 130 interrupted; ``--out`` defaults to
``results/sweep.csv``; an existing file needs ``--resume`` (keep the complete
rows, run the others; a row cut by a kill is dropped) or ``--overwrite``.
The signals are real: SIGINT (Ctrl-C) and SIGKILL sent to the master's
process, a subprocess running the command line, with ``--workers 0`` so that
the master is the only process (nothing is left running).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from cosim import cli

pytestmark = pytest.mark.slow

# A run that fails (not diverges): a step of 5001 s needs more than 10^6
# internal steps, which the FMU refuses (README, "Refusals"); the step of 1 s
# diverges within a few steps, a result.
FAILING = ["--grid", "step=1,5001", "--t-end", "10002", "--controllers", "smc-sat"]
# Many ten-second runs (~40 ms each here): long enough to be interrupted.
LONG = ["--grid", "theta2_0=-0.25:0.25:121", "--controllers", "smc-sat,smc-ann"]
LONG_RUNS = 242
SMALL = ["--grid", "theta2_0=0.1,0.2", "--controllers", "smc-sat", "--t-end", "1"]
# Seconds to wait for the first finished rows of the long sweep (a batch is
# ~0.25 s of work; a loaded 2-core machine may be several times slower).
FIRST_ROWS_TIMEOUT = 120
SUMMARY = re.compile(r"wrote (\d+) of (\d+) runs to .* \((\d+) kept, (\d+) run in")


def command(*args, fmu):
    return [
        sys.executable,
        "-m",
        "cosim",
        "sweep",
        *map(str, args),
        "--workers",
        "0",
        "--no-progress",
        "--fmu",
        str(fmu),
    ]


def run(*args, fmu, cwd):
    return subprocess.run(
        command(*args, fmu=fmu), cwd=cwd, capture_output=True, text=True, timeout=600
    )


def summary(stdout: str) -> tuple[int, int, int, int]:
    m = SUMMARY.search(stdout)
    assert m, stdout
    return tuple(int(g) for g in m.groups())


def complete_rows(path) -> list[str]:
    """The data lines that end with a newline (a line cut by a kill has none)."""
    lines = path.read_text().splitlines(keepends=True)
    return [line for line in lines[1:] if line.endswith("\n")]


def start_and_wait_for_rows(out, fmu, cwd, rows=2):
    """Start the long sweep; return the process once ``out`` holds ``rows`` finished rows."""
    proc = subprocess.Popen(
        command(*LONG, "--out", out, fmu=fmu),
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + FIRST_ROWS_TIMEOUT
    while time.monotonic() < deadline:
        if out.is_file() and len(complete_rows(out)) >= rows:
            return proc
        if proc.poll() is not None:
            break
        time.sleep(0.02)
    proc.kill()
    proc.communicate()
    pytest.fail(
        f"the sweep wrote no {rows} rows within {FIRST_ROWS_TIMEOUT} s (exit {proc.returncode})"
    )


def test_some_failed_runs_are_exit_1_and_the_finished_rows_are_kept(plant_fmu, tmp_path):
    out = tmp_path / "failing.csv"
    p = run(*FAILING, "--out", out, fmu=plant_fmu, cwd=tmp_path)
    assert p.returncode == 1, p.stderr
    assert "error: 1 runs failed (first: run 1:" in p.stderr
    assert "1000000 internal steps" in p.stderr and "Traceback" not in p.stderr
    assert summary(p.stdout)[:2] == (1, 2)
    frame = pd.read_csv(out)
    assert frame["run"].tolist() == [0] and frame["step"].tolist() == [1.0]
    assert frame["diverged_at"].notna().all()  # the 1 s step diverged: a result


def test_ctrl_c_is_exit_130_and_keeps_the_finished_rows_sorted(plant_fmu, tmp_path):
    out = tmp_path / "interrupted.csv"
    proc = start_and_wait_for_rows(out, plant_fmu, tmp_path)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    frame = pd.read_csv(out)
    assert 2 <= len(frame) < LONG_RUNS
    assert frame["run"].is_monotonic_increasing and frame["run"].is_unique
    assert frame["controller"].notna().all() and frame["iae_theta2"].notna().all()
    text = out.read_text()
    assert text.endswith("\n") and len(complete_rows(out)) == len(frame)
    # --resume keeps them and runs the others.
    p = run(*LONG, "--out", out, "--resume", fmu=plant_fmu, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert summary(p.stdout) == (LONG_RUNS, LONG_RUNS, len(frame), LONG_RUNS - len(frame))
    assert out.read_text().startswith(text[: text.index("\n") + 1])
    resumed = out.read_text().splitlines(keepends=True)
    for line in text.splitlines(keepends=True)[1:]:
        assert line in resumed


def test_resume_after_sigkill_reruns_exactly_the_missing_runs(plant_fmu, tmp_path):
    out = tmp_path / "killed.csv"
    proc = start_and_wait_for_rows(out, plant_fmu, tmp_path, rows=3)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    kept = complete_rows(out)
    assert 3 <= len(kept) < LONG_RUNS
    p = run(*LONG, "--out", out, "--resume", fmu=plant_fmu, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert summary(p.stdout) == (LONG_RUNS, LONG_RUNS, len(kept), LONG_RUNS - len(kept))
    lines = out.read_text().splitlines(keepends=True)
    assert [int(line.split(",", 1)[0]) for line in lines[1:]] == list(range(LONG_RUNS))
    for line in kept:
        assert line in lines  # the finished rows are kept as they were
    # And it is the file of an uninterrupted sweep, byte for byte.
    fresh = tmp_path / "fresh.csv"
    p = run(*LONG, "--out", fresh, fmu=plant_fmu, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert out.read_bytes() == fresh.read_bytes()


def _main(args, cwd, monkeypatch, capsys):
    monkeypatch.chdir(cwd)
    status = cli.main(["sweep", *map(str, args), "--workers", "0", "--no-progress"])
    return status, capsys.readouterr()


def test_default_out_is_results_sweep_csv(plant_fmu, tmp_path, monkeypatch, capsys):
    status, io_ = _main([*SMALL, "--fmu", plant_fmu], tmp_path, monkeypatch, capsys)
    assert status == 0, io_.err
    frame = pd.read_csv(tmp_path / "results" / "sweep.csv")
    assert frame["theta2_0"].tolist() == [0.1, 0.2]
    assert os.listdir(tmp_path) == ["results"]


def test_existing_out_needs_resume_or_overwrite_and_overwrite_replaces_it(
    plant_fmu, tmp_path, monkeypatch, capsys
):
    fresh, out = tmp_path / "fresh.csv", tmp_path / "old.csv"
    assert (
        _main([*SMALL, "--fmu", plant_fmu, "--out", fresh], tmp_path, monkeypatch, capsys)[0] == 0
    )
    # A file of another specification (other controllers, other grid).
    other = ["--grid", "theta2_0=0.3", "--controllers", "smc-ann", "--t-end", "1"]
    assert _main([*other, "--fmu", plant_fmu, "--out", out], tmp_path, monkeypatch, capsys)[0] == 0
    before = out.read_bytes()
    status, io_ = _main([*SMALL, "--fmu", plant_fmu, "--out", out], tmp_path, monkeypatch, capsys)
    assert status == 2 and "--resume" in io_.err and "--overwrite" in io_.err
    assert out.read_bytes() == before
    status, io_ = _main(
        [*SMALL, "--fmu", plant_fmu, "--out", out, "--overwrite"], tmp_path, monkeypatch, capsys
    )
    assert status == 0, io_.err
    assert out.read_bytes() == fresh.read_bytes()
    assert summary(io_.out)[2:] == (0, 2)
