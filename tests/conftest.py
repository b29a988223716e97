"""Shared fixtures: the built plant FMU."""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

import pytest

try:  # Tests never write into the working tree: hypothesis' cache goes to a temp dir.
    from hypothesis.configuration import set_hypothesis_home_dir

    _HYPOTHESIS_HOME = tempfile.mkdtemp(prefix="hypothesis-")
    set_hypothesis_home_dir(_HYPOTHESIS_HOME)
    atexit.register(shutil.rmtree, _HYPOTHESIS_HOME, ignore_errors=True)
except ImportError:
    pass

ROOT = Path(__file__).resolve().parents[1]
PLANT_FMU = ROOT / "build" / "FurutaPendulum.fmu"


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    """Path of build/FurutaPendulum.fmu; the suite is run after ``make fmu``."""
    if not PLANT_FMU.is_file():
        pytest.skip(f"{PLANT_FMU} not built: run 'make fmu' (make test does it)")
    return PLANT_FMU
