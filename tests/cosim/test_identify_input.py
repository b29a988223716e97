"""Bad input to ``identify`` gets one line naming the row or column, exit 2, and no file."""

from __future__ import annotations

import subprocess
import sys

import pytest

from cosim.cli import EXIT_USAGE, main
from cosim.identification import ColumnMap, RecordingError, read_recording

GOOD = "time,theta1,theta2\n" + "".join(f"{0.05 * k!r},0.0,{3.0 + 0.01 * k!r}\n" for k in range(40))


def _write(tmp_path, text: str):
    path = tmp_path / "rec.csv"
    path.write_text(text)
    return path


def _identify(tmp_path, capsys, data, *extra):
    out = tmp_path / "out" / "FIT.json"
    code = main(["identify", "--data", str(data), "--out", str(out), *extra])
    err = capsys.readouterr().err
    return code, err, out


def _replace_line(text: str, index: int, line: str) -> str:
    lines = text.splitlines()
    lines[index] = line
    return "\n".join(lines) + "\n"


CASES = {
    # name: (recording text, words the one line must hold)
    "non-monotonic time": (
        _replace_line(GOOD, 5, "0.1,0.0,3.04"),
        ("row 6", "'time'", "does not increase"),
    ),
    "repeated time": (
        _replace_line(GOOD, 5, f"{0.05 * 3!r},0.0,3.04"),
        ("row 6", "does not increase"),
    ),
    "NaN": (_replace_line(GOOD, 10, "0.45,nan,3.09"), ("row 11", "'theta1'", "not finite")),
    "not a number": (_replace_line(GOOD, 3, "0.1,0.0,abc"), ("row 4", "'theta2'", "not a number")),
    "missing column": (
        "time,theta1\n" + "".join(f"{0.1 * k},0.0\n" for k in range(30)),
        ("missing column 'theta2'",),
    ),
    "fewer samples than parameters": (
        "time,theta1,theta2\n" + "".join(f"{0.1 * k},0.0,3.0\n" for k in range(12)),
        ("12 samples", "12 unknowns"),
    ),
    "ragged row": (_replace_line(GOOD, 7, "0.3,0.0"), ("row 8", "2 fields")),
    "empty file": ("", ("empty file",)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_recording_is_one_line_exit_2_and_no_file(tmp_path, capsys, case):
    text, words = CASES[case]
    code, err, out = _identify(tmp_path, capsys, _write(tmp_path, text))
    assert code == EXIT_USAGE
    assert err.count("\n") == 1 and err.startswith("error: "), err
    for word in words:
        assert word in err, (word, err)
    assert not out.exists() and not out.with_suffix(".png").exists()


@pytest.mark.parametrize(
    "flags, words",
    [
        (["--fit", "l1,nope"], ("unknown plant parameter 'nope'",)),
        (["--fit", "l1,l1"], ("fitted twice",)),
        (["--fit", "tau_max"], ("tau_max cannot be fitted",)),
        (["--fit", "l1", "--fix", "l1=0.1"], ("l1 is both fitted and fixed",)),
        (["--fix", "m2=-1"], ("m2", "> 0")),
        (["--start", "m2=0.5"], ("start value", "m2", "not fitted")),
        (["--horizons", "0.5,0.2,1"], ("horizons",)),
        (["--column", "theta2=pendulum"], ("missing column 'pendulum'",)),
        (["--sign", "theta1=2"], ("sign of theta1",)),
        (["--column", "speed=x"], ("SIGNAL",)),
        (["--fmu", "nowhere.fmu"], ("plant FMU not found",)),
    ],
)
def test_bad_options_are_one_line_exit_2_and_no_file(tmp_path, capsys, flags, words):
    code, err, out = _identify(tmp_path, capsys, _write(tmp_path, GOOD), *flags)
    assert code == EXIT_USAGE
    assert err.count("\n") == 1, err
    for word in words:
        assert word in err, (word, err)
    assert not out.exists() and not out.with_suffix(".png").exists()


def test_missing_recording(tmp_path, capsys):
    code, err, out = _identify(tmp_path, capsys, tmp_path / "absent.csv")
    assert code == EXIT_USAGE and "recording not found" in err and not out.exists()


def test_the_installed_command_exits_2(tmp_path):
    data = _write(tmp_path, _replace_line(GOOD, 5, "0.1,0.0,3.04"))
    out = tmp_path / "FIT.json"
    proc = subprocess.run(
        [sys.executable, "-m", "cosim", "identify", "--data", str(data), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert proc.returncode == EXIT_USAGE
    assert proc.stderr.count("\n") == 1 and "row 6" in proc.stderr, proc.stderr
    assert proc.stdout == "" and not out.exists()


def test_mapping_of_names_signs_and_offsets(tmp_path):
    path = _write(tmp_path, "t,phi,theta,u\n0.0,0.1,3.0,0.5\n0.02,0.2,3.1,-0.5\n")
    rec = read_recording(
        path,
        ColumnMap(
            {"time": "t", "theta1": "phi", "theta2": "theta", "tau": "u"},
            {"theta1": -1},
            {"theta2": 0.25},
        ),
    )
    assert rec.time.tolist() == [0.0, 0.02]
    assert rec.theta1.tolist() == [-0.1, -0.2]
    assert rec.theta2.tolist() == [3.25, 3.35]
    assert rec.tau.tolist() == [0.5, -0.5] and rec.has_torque and rec.excited


def test_absent_torque_is_zero(tmp_path):
    rec = read_recording(_write(tmp_path, GOOD))
    assert not rec.has_torque and not rec.excited and rec.tau.tolist() == [0.0] * 40


def test_a_mapped_torque_column_must_exist(tmp_path):
    with pytest.raises(RecordingError, match="missing column 'torque'"):
        read_recording(_write(tmp_path, GOOD), ColumnMap({"tau": "torque"}))
