"""Fixtures of the documentation's tests: the site built once per session."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def build_site(dest: Path) -> subprocess.CompletedProcess:
    """``mkdocs build --strict`` of this checkout into ``dest`` (as ``make docs`` does)."""
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "mkdocs",
            "build",
            "--strict",
            "--config-file",
            str(ROOT / "mkdocs.yml"),
            "--site-dir",
            str(dest),
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture(scope="session")
def built_site(tmp_path_factory) -> Path:
    """The site, built strictly into a temporary folder; a failed build fails the test."""
    pytest.importorskip("mkdocs", reason="mkdocs is not installed: pip install -e '.[test]'")
    dest = tmp_path_factory.mktemp("site")
    done = build_site(dest)
    assert done.returncode == 0, f"mkdocs build --strict failed:\n{done.stderr}"
    return dest
