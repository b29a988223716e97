"""Shared fixtures: the built plant FMU."""

from __future__ import annotations

import atexit
import functools
import shutil
import sys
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
TESTS = Path(__file__).resolve().parent

# The test folders mirror the packages (tests/cosim, tests/native, ...) and have no
# __init__.py: pytest imports each test file by its own name, so the names are unique
# across the folders.  A test that uses another file's oracle or tolerance (its one
# place) imports that file by name wherever the two sit; so every folder is on the
# path, not only those of the files collected so far.
for _folder in sorted(p for p in TESTS.iterdir() if p.is_dir() and any(p.glob("test_*.py"))):
    if str(_folder) not in sys.path:
        sys.path.append(str(_folder))

PLANT_FMU = ROOT / "build" / "FurutaPendulum.fmu"
PLANT_FMU3 = ROOT / "build" / "fmi3" / "FurutaPendulum.fmu"


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    """Path of build/FurutaPendulum.fmu; the suite is run after ``make fmu``."""
    if not PLANT_FMU.is_file():
        pytest.skip(f"{PLANT_FMU} not built: run 'make fmu' (make test does it)")
    return PLANT_FMU


@pytest.fixture(scope="session")
def plant_fmu3() -> Path:
    """Path of build/fmi3/FurutaPendulum.fmu (the FMI 3.0 plant), after ``make fmu``."""
    if not PLANT_FMU3.is_file():
        pytest.skip(f"{PLANT_FMU3} not built: run 'make fmu' (make test does it)")
    return PLANT_FMU3


GOLDEN_GENERATOR = ROOT / "tests" / "golden" / "generate_golden.py"


def load_golden_generator():
    """The independent golden generator as a module (it imports nothing of the project)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("generate_golden", GOLDEN_GENERATOR)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # module level imports only math, sys, pathlib
    return module


@pytest.fixture(scope="session")
def golden_generator():
    """``tests/golden/generate_golden.py``: an oracle written without the project's code."""
    return load_golden_generator()


@functools.cache
def _golden_equations():
    # Kept for the process (a sympy derivation takes seconds): it depends on
    # the generator's file only, never on the project's code.
    return load_golden_generator().derive_equations()


@pytest.fixture(scope="session")
def golden_equations():
    """(accel, mass, force) of the generator's sympy derivation from the Lagrangian."""
    return _golden_equations()


@functools.cache
def _golden_friction_equations():
    return load_golden_generator().derive_friction_equations()


@pytest.fixture(scope="session")
def golden_friction_equations():
    """(accel, force) of the generator's derivation with a torque limit and Coulomb friction."""
    return _golden_friction_equations()


# No silent skips in CI: with CI=true every skip fails, with its reason (tests/ci_no_skip.py).
from ci_no_skip import pytest_make_collect_report, pytest_runtest_makereport  # noqa: E402,F401
