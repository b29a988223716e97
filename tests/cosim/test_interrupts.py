"""Ctrl-C and SIGTERM as a user sends them: ``python -m cosim run`` in a subprocess.

The FMUs run Python in the master's interpreter: a KeyboardInterrupt raised
inside a slave's call makes pythonfmu return fmi2Fatal or crash.  The master
records SIGINT and SIGTERM and stops at the next step boundary
(:mod:`cosim.interrupts`).  Each try sends one signal at another moment of a
long run, from the first moment cosim's handler is in place (start-up, FMU
instantiation) to the writing of the CSV, with the child's default signal
handling; every try must end with exit status 130 (143 for SIGTERM), one line
on stderr and no traceback, no core dump, and at the output path either
nothing or a complete CSV (never a half-written one), no temporary file left.

Before cosim's first line runs (CPython's own start-up, about 25 ms here), a
signal kills the interpreter or raises inside runpy: out of the project's
reach.  The tries therefore start from the moment the child catches SIGTERM,
which only :func:`cosim.interrupts.install` does (``SigCgt`` in
``/proc/<pid>/status``).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim.plant import FmuNotBuiltError, plant_fmu

# [s] of simulated time: a run of about 6 s with the default (native) plant at about 600x
# real time (the loop starts after ~0.6 s), still going at the last delay below even on a
# machine twice as fast; a shorter run could finish first, and a signal after the last
# file is written is not an interruption.
T_END = "3600"
#: Delays after the handler is in place [s]: start-up and FMU instantiation (the first
#: tenths of a second), then the closed loop.
SIGINT_DELAYS = (
    0.0,
    0.0,
    0.001,
    0.002,
    0.005,
    0.01,
    0.02,
    0.03,
    0.05,
    0.07,
    0.1,
    0.13,
    0.16,
    0.2,
    0.25,
    0.3,
    0.35,
    0.4,
    0.5,
    0.6,
    0.7,
    0.85,
    1.0,
    1.2,
    1.5,
    2.0,
    2.5,
)
SIGTERM_DELAYS = (0.0, 0.2, 1.0)
TIMEOUT = 120  # safety net of one try [s]; a try ends within about a second of its signal
POLL = 0.0005  # [s] between two looks at the child

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not sys.platform.startswith("linux"), reason="reads /proc/<pid>/status: Linux only"
    ),
]


def _catches_sigterm(pid: int) -> bool:
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = int(re.search(r"^SigCgt:\s*([0-9a-f]+)", text, re.M).group(1), 16)
    return bool(caught >> (signal.SIGTERM - 1) & 1)


def _start(out: Path) -> subprocess.Popen:
    fmu = plant_fmu(None)
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cosim",
            "run",
            "--t-end",
            T_END,
            "--fmu",
            str(fmu),
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=out.parent,
    )


def _wait_until(p: subprocess.Popen, ready, what: str) -> None:
    deadline = time.monotonic() + TIMEOUT
    while not ready():
        assert p.poll() is None, f"the run ended before {what}: {p.stderr.read()[-2000:]}"
        assert time.monotonic() < deadline, f"no {what} within {TIMEOUT} s"
        time.sleep(POLL)


def _try(tmp_path: Path, n: int, signum: int, delay: float | None) -> tuple[int, str]:
    """One run, one signal ``delay`` s after the handler is in place (None: when the CSV's
    temporary file appears); its exit status and stderr, after the file checks."""
    folder = tmp_path / f"try{n}"
    folder.mkdir()
    out = folder / "run.csv"
    p = _start(out)
    try:
        _wait_until(p, lambda: _catches_sigterm(p.pid), "signal handler")
        if delay is None:
            _wait_until(p, lambda: any(folder.glob(".run.csv.*.tmp")), "CSV being written")
        else:
            time.sleep(delay)
        p.send_signal(signum)
        _, err = p.communicate(timeout=TIMEOUT)
    finally:
        p.kill()
        p.wait()
    left = sorted(f.name for f in folder.iterdir() if f.name != "run.csv")
    assert left == [], (n, left)
    if out.exists():  # finished before the signal was seen: complete, never a half file
        text = out.read_text()
        lines = text.splitlines()
        assert text.endswith("\n") and lines[0].startswith('"time"'), n
        assert float(lines[-1].split(",")[0]) == float(T_END), (n, lines[-1][:80])
    return p.returncode, err


@pytest.fixture(scope="module")
def fmu():
    try:
        return plant_fmu(None)
    except FmuNotBuiltError as exc:
        pytest.skip(str(exc))


def test_every_interrupt_ends_with_exit_130_and_no_half_written_file(fmu, tmp_path):
    tries = (
        [(signal.SIGINT, d) for d in SIGINT_DELAYS]
        + [(signal.SIGINT, None)] * 2
        + [(signal.SIGTERM, d) for d in SIGTERM_DELAYS]
        + [(signal.SIGTERM, None)]
    )
    assert len(tries) >= 30
    results = []
    for n, (signum, delay) in enumerate(tries):
        status, err = _try(tmp_path, n, signum, delay)
        results.append((signum.name, delay, status, err.strip()))
    expected = {"SIGINT": 130, "SIGTERM": 143}
    for name, delay, status, err in results:
        assert status == expected[name], (name, delay, status, err[-2000:])
        assert "Traceback" not in err, (name, delay, err[-2000:])
        assert re.fullmatch(r"interrupted( at t = [0-9.e+-]+ s)?", err), (name, delay, err)
    # The tries reached the closed loop and stopped it there (not all before it).
    times = [float(m.group(1)) for *_, err in results if (m := re.search(r"at t = (\S+) s", err))]
    assert any(t > 0 for t in times), results


def test_sigterm_stops_an_inline_sweep_with_143_and_keeps_its_rows(fmu, tmp_path):
    out = tmp_path / "sweep.csv"
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cosim",
            "sweep",
            "--grid",
            "lambda_u=1:4:200",
            "--workers",
            "0",
            "--no-progress",
            "--fmu",
            str(fmu),
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    try:
        _wait_until(p, lambda: out.is_file() and out.read_text().count("\n") >= 3, "finished rows")
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=TIMEOUT)
    finally:
        p.kill()
        p.wait()
    assert p.returncode == 143, err
    assert "Traceback" not in err
    match = re.search(r"^interrupted: (\d+) of 600 runs in ", err, re.M)
    assert match, err
    assert out.read_text().count("\n") == 1 + int(match.group(1))


def test_ctrl_c_to_the_process_group_stops_a_dask_sweep_cleanly(fmu, tmp_path):
    """A terminal sends Ctrl-C to every process of the group, the LocalCluster's workers
    too: they ignore it (their FMUs would take it inside the slave), the master stops."""
    out = tmp_path / "sweep.csv"
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cosim",
            "sweep",
            "--grid",
            "lambda_u=1:4:400",
            "--workers",
            "2",
            "--no-progress",
            "--fmu",
            str(fmu),
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        start_new_session=True,
    )
    try:
        _wait_until(p, lambda: out.is_file() and out.read_text().count("\n") >= 3, "finished rows")
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=TIMEOUT)
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        p.wait()
    assert p.returncode == 130, err
    assert "Traceback" not in err and "malloc" not in err and "fatal" not in err.lower(), err
    assert re.search(r"^interrupted: \d+ of 1200 runs in ", err, re.M), err


_SIMULATE = """
import os, signal, threading, cosim
# Ctrl-C as an interactive Python has it, whatever this process inherited (a shell
# starts a background job with SIGINT ignored, and an ignored signal is inherited)
signal.signal(signal.SIGINT, signal.default_int_handler)
# 3000 s of simulated time take far longer than the timer's second: the signal always
# arrives during the run.
scenario = cosim.make_scenario("demo", t_end=3000.0)
threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()
try:
    cosim.simulate(scenario)
except KeyboardInterrupt as exc:
    print("interrupted", exc.time)
# The instance is freed and the FMU usable again; Ctrl-C is Python's again outside.
print(cosim.simulate(cosim.make_scenario("demo", t_end=0.1)).frame.shape[0])
print(signal.getsignal(signal.SIGINT) is signal.default_int_handler)
"""


def test_simulate_raises_keyboard_interrupt_at_a_step_boundary(fmu, tmp_path):
    p = subprocess.run(
        [sys.executable, "-c", _SIMULATE],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    word, t = p.stdout.splitlines()[0].split()
    step = 0.01  # the demo's communication step [s]
    assert word == "interrupted" and float(t) >= 0
    assert abs(float(t) / step - round(float(t) / step)) < 1e-6  # on the grid
    assert p.stdout.splitlines()[1:] == ["11", "True"]


def _command_try(tmp_path: Path, name: str, args: list[str], delay: float) -> tuple[int, str]:
    """``python -m cosim ARGS`` in ``tmp_path/name``, SIGINT ``delay`` s after the handler."""
    folder = tmp_path / name
    folder.mkdir()
    p = subprocess.Popen(
        [sys.executable, "-m", "cosim", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=folder,
    )
    try:
        _wait_until(p, lambda: _catches_sigterm(p.pid), "signal handler")
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=TIMEOUT)
    finally:
        p.kill()
        p.wait()
    left = sorted(str(f.relative_to(folder)) for f in folder.rglob("*.tmp"))
    assert left == [], (name, left)
    return p.returncode, err.strip()


@pytest.mark.parametrize("delay", [0.05, 1.0])
def test_ctrl_c_stops_compare_run_system_and_report_with_130(fmu, tmp_path, delay):
    """The other commands of the one mechanism: each stopped with exit 130, one line."""
    from cosim.config import make_scenario
    from cosim.system import build_system_files

    # A system whose experiment lasts long enough to be still running at the signal: the
    # default plant's folder holds the native FMUs, whose system runs at about 1900x real
    # time, so 7200 s take about 4 s.
    ssp, _ = build_system_files(make_scenario("demo", t_end=7200.0), fmu.parent, tmp_path)
    commands = {
        "compare": ["compare", "--t-end", T_END, "--fmu", str(fmu), "--out-dir", "out"],
        "system": ["system", str(ssp), "--out", "system.csv"],
        "report": [
            "report",
            "--basin",
            "5",
            "--mc-samples",
            "4",
            "--t-end",
            "10",
            "--workers",
            "0",
            "--no-progress",
            "--fmu",
            str(fmu),
            "--out-dir",
            "out",
        ],
    }
    for name, args in commands.items():
        status, err = _command_try(tmp_path, f"{name}-{delay}", args, delay)
        assert status == 130, (name, status, err[-2000:])
        assert "Traceback" not in err, (name, err[-2000:])
        assert re.fullmatch(
            r"interrupted(: \d+ of \d+ runs in \S+| at t = \S+ s)?", err.splitlines()[-1]
        ), (name, err)
