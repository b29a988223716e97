"""The FMU in Python hosts after the native loader: nothing changes for them.

The loader must use the CPython already in a Python process, never load a
second one, whether that interpreter is a shared libpython (the project's
venv) or statically linked into its executable (Debian's /usr/bin/python3,
whose C API comes from the executable).  Oracle: fmpy in the project's venv
(a second Python installation) on the same experiment, bit for bit.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

STATIC_PYTHON = Path("/usr/bin/python3")
TIMEOUT = 600  # creating the venv installs fmpy from the package index

pytestmark = pytest.mark.slow

# simulate_fmu with an input and start values; prints the result and which
# libpython files are mapped into the process.
_SCRIPT = r"""
import json, sys
import numpy as np
from fmpy import simulate_fmu
n, h = 100, 0.01
t = np.arange(n + 1) * h
signal = np.array(list(zip(t, 0.05 * np.sin(7 * t))), dtype=[("time", float), ("tau", float)])
r = simulate_fmu(sys.argv[1], start_time=0.0, stop_time=n * h, output_interval=h, input=signal,
                 start_values={"theta2_0": 0.3, "c1": 0.01},
                 output=["theta1", "theta2", "omega1", "omega2"])
maps = {line.split()[-1] for line in open("/proc/self/maps") if "libpython" in line}
print(json.dumps({"rows": [list(map(float, row)) for row in r], "libpython": sorted(maps),
                  "version": sys.version}))
"""


def _run(python: Path, fmu: Path) -> dict:
    result = subprocess.run(
        [str(python), "-c", _SCRIPT, str(fmu)], capture_output=True, text=True, timeout=TIMEOUT
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.splitlines()[-1])


def _fmpy_version() -> str:
    import fmpy

    return fmpy.__version__


@pytest.fixture(scope="module")
def static_venv(tmp_path_factory) -> Path:
    """A venv of Debian's statically linked CPython with the project's fmpy version."""
    if not STATIC_PYTHON.is_file():
        pytest.skip(f"{STATIC_PYTHON} not installed: no statically linked CPython to try")
    ldd = subprocess.run(["ldd", str(STATIC_PYTHON.resolve())], capture_output=True, text=True)
    if "libpython" in ldd.stdout:
        pytest.skip(f"{STATIC_PYTHON} is linked to a shared libpython, not static")
    venv = tmp_path_factory.mktemp("static-venv")
    subprocess.run([str(STATIC_PYTHON), "-m", "venv", str(venv)], check=True, timeout=TIMEOUT)
    python = venv / "bin" / "python"
    subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", f"fmpy=={_fmpy_version()}"],
        check=True,
        timeout=TIMEOUT,
    )
    return python


def test_fmpy_in_a_static_cpython_gives_the_same_bits(plant_fmu, static_venv):
    static = _run(static_venv, plant_fmu)
    shared = _run(Path(sys.executable), plant_fmu)
    assert static["version"] != shared["version"]  # really two installations
    # Static: no libpython mapped at all, the loader used the executable's CPython.
    assert static["libpython"] == []
    # Shared: exactly the interpreter's own libpython, no second one loaded.
    assert len(shared["libpython"]) == 1
    assert_array_equal(np.array(static["rows"]), np.array(shared["rows"]))
