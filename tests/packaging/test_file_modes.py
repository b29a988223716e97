"""Every file a user gets has the mode a new file gets under the user's umask.

FMUs, the system files (``.ssp``, the OSP folder: ``OspSystemStructure.xml``
and its copies of the FMUs), CSVs and figures are written through temporary
files (``mkstemp`` makes them 0600) and renamed: each writer must set
``0666 & ~umask``.  Run as a user would, in subprocesses with a umask other
than the usual 022, so that a writer that forgets it (0600) or ignores the
umask (0644) is caught.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
UMASK = 0o027  # group may read, others nothing: differs from mkstemp's 0600 and from 0644
EXPECTED = 0o666 & ~UMASK
TIMEOUT = 300  # safety net per command [s]; each takes seconds

pytestmark = pytest.mark.slow


def _run(*args, cwd: Path) -> None:
    subprocess.run(
        [sys.executable, *args],
        cwd=cwd,
        check=True,
        capture_output=True,
        timeout=TIMEOUT,
        preexec_fn=lambda: os.umask(UMASK),
    )


def test_every_output_file_gets_the_umask_mode(tmp_path):
    build = tmp_path / "build"
    _run("-m", "fmu_src.packaging.build", "--dest", str(build), cwd=ROOT)
    _run("-m", "cosim.system", "--dest", str(build), cwd=ROOT)
    out = tmp_path / "results"
    _run(
        "-m",
        "cosim",
        "compare",
        "--t-end",
        "0.5",
        "--fmu",
        str(build / "FurutaPendulum.fmu"),
        "--out-dir",
        str(out),
        cwd=tmp_path,
    )
    _run(
        "-m",
        "cosim",
        "run",
        "--t-end",
        "0.5",
        "--fmu",
        str(build / "FurutaPendulum.fmu"),
        "--out",
        str(out / "run.csv"),
        cwd=tmp_path,
    )
    files = sorted(p for p in [*build.rglob("*"), *out.rglob("*")] if p.is_file())
    kinds = {p.suffix for p in files}
    assert {".fmu", ".ssp", ".xml", ".csv", ".png"} <= kinds
    modes = {str(p.relative_to(tmp_path)): oct(stat.S_IMODE(p.stat().st_mode)) for p in files}
    assert modes == {name: oct(EXPECTED) for name in modes}
