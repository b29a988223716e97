"""Shared fixtures: the built plant FMU."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PLANT_FMU = ROOT / "build" / "FurutaPendulum.fmu"


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    """Path of build/FurutaPendulum.fmu; the suite is run after ``make fmu``."""
    if not PLANT_FMU.is_file():
        pytest.skip(f"{PLANT_FMU} not built: run 'make fmu' (make test does it)")
    return PLANT_FMU
