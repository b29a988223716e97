"""The CI rule of ``tests/ci_no_skip.py``: with CI=true a skip fails the run, with its reason.

Runs pytest in a subprocess on a throw-away test file, in ``tmp_path``,
with only that plugin loaded.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent

SKIPPING = """
import pytest

def test_needs_gcc():
    pytest.skip("gcc not found: the native host cannot be compiled")

@pytest.mark.xfail(reason="a known defect", strict=True)
def test_expected_failure():
    assert False

def test_passes():
    pass
"""


def run_pytest(tmp_path, source: str, ci: str | None):
    (tmp_path / "test_probe.py").write_text(source)
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    if ci is not None:
        env["CI"] = ci
    env["PYTHONPATH"] = os.pathsep.join([str(TESTS), env.get("PYTHONPATH", "")])
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-p",
            "ci_no_skip",
            "-q",
            "-p",
            "no:cacheprovider",
            "test_probe.py",
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_a_skip_fails_under_ci_with_its_reason(tmp_path):
    p = run_pytest(tmp_path, SKIPPING, "true")
    assert p.returncode == 1, p.stdout
    assert "1 failed, 1 passed, 1 xfailed" in p.stdout
    assert "skipped under CI=true" in p.stdout
    assert "gcc not found: the native host cannot be compiled" in p.stdout


@pytest.mark.parametrize("ci", [None, "", "false"])
def test_outside_ci_a_skip_is_a_skip(tmp_path, ci):
    p = run_pytest(tmp_path, SKIPPING, ci)
    assert p.returncode == 0, p.stdout
    assert "1 passed, 1 skipped, 1 xfailed" in p.stdout


def test_a_module_level_skip_fails_under_ci(tmp_path):
    p = run_pytest(tmp_path, 'import pytest\npytest.importorskip("no_such_module_x")\n', "true")
    assert p.returncode != 0, p.stdout
    assert "skipped under CI=true" in p.stdout and "no_such_module_x" in p.stdout
