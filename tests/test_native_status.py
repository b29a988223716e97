"""The FMUs' statuses as a native host reads them: tools/fmi_host/status_host.c.

pythonfmu 0.7 and pythonfmu3 0.3 return OK from a call the slave refuses (the
slave can only log its refusal at status error).  The FMUs' native loader sees
the message and returns fmi2Error / fmi3Error.  The host here is C, reads only
the statuses (no Python, no fmpy), and runs calls that FMI says must fail next
to calls that must succeed: a loader that returned error always, or never,
fails this test.  Value references come from the modelDescription, read here.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

ROOT = Path(__file__).resolve().parents[1]
HOST_SOURCE = ROOT / "tools" / "fmi_host" / "status_host.c"
TIMEOUT = 120  # safety net of one host run [s]; it takes about a second
OK, ERROR = 0, 3  # fmi2OK/fmi3OK, fmi2Error/fmi3Error

#: Each call of the host's sequence and the status FMI requires of it.
EXPECTED = {
    2: [("setupExperiment", OK), ("getReal(unknown)", ERROR), ("setReal(unknown)", ERROR),
        ("enterInitializationMode", OK), ("exitInitializationMode", OK),
        # The FMI 2.0 slave accepts a fixed parameter after initialization without
        # effect (fmu_src/framework/slave.py, initial_value_setter): no refusal, OK.
        ("setReal(fixed parameter)", OK), ("getReal(output)", OK),
        ("setReal(tau = NaN)", OK), ("doStep(after NaN)", ERROR), ("doStep(h = 0)", ERROR),
        ("setReal(tau = 0)", OK), ("doStep", OK), ("getReal(output)", OK), ("terminate", OK)],
    3: [("getFloat64(unknown)", ERROR), ("setFloat64(unknown)", ERROR),
        ("enterInitializationMode", OK), ("exitInitializationMode", OK),
        ("setFloat64(fixed parameter)", ERROR), ("getFloat64(output)", OK),
        ("setFloat64(tau = NaN)", OK), ("doStep(after NaN)", ERROR), ("doStep(h = 0)", ERROR),
        ("setFloat64(tau = 0)", OK), ("doStep", OK), ("getFloat64(output)", OK),
        ("terminate", OK)],
}
FMUS = {2: ROOT / "build" / "FurutaPendulum.fmu", 3: ROOT / "build" / "fmi3" / "FurutaPendulum.fmu"}


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def fmi(request) -> int:
    return request.param


def _compile(version: int, folder: Path) -> Path:
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not found: the native host cannot be compiled")
    if not sys.platform.startswith("linux"):
        pytest.skip("the host loads the linux binaries with dlopen: Linux only")
    import fmpy

    exe = folder / f"status_host{version}"
    build = subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2",
                            f"-DFMI_VERSION={version}", "-I",
                            str(Path(fmpy.__file__).parent / "c-code"), str(HOST_SOURCE),
                            "-o", str(exe), "-ldl"], capture_output=True, text=True,
                           timeout=TIMEOUT)
    assert build.returncode == 0, build.stderr
    return exe


def _arguments(version: int, folder: Path) -> list[str]:
    """FMU_DIR MODEL_ID TOKEN VR_M2 VR_TAU VR_THETA1, from the modelDescription."""
    fmu = FMUS[version]
    if not fmu.is_file():
        pytest.skip(f"{fmu} not built: run 'make fmu'")
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    root = ET.parse(folder / "modelDescription.xml").getroot()
    if version == 2:
        token = root.get("guid")
        variables = root.iter("ScalarVariable")
    else:
        token = root.get("instantiationToken")
        variables = root.find("ModelVariables")
    vr = {v.get("name"): v.get("valueReference") for v in variables}
    return [str(folder), "FurutaPendulum", token, vr["m2"], vr["tau"], vr["theta1"]]


def test_a_native_host_reads_error_from_every_refused_call(fmi, tmp_path):
    exe = _compile(fmi, tmp_path)
    args = _arguments(fmi, tmp_path / "fmu")
    result = subprocess.run([str(exe), *args], capture_output=True, text=True,
                            env={"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"}, timeout=TIMEOUT)
    assert result.returncode == 0, result.stderr
    calls = [(line.rsplit(" ", 1)[0], int(line.rsplit(" ", 1)[1]))
             for line in result.stdout.splitlines()]
    assert calls == EXPECTED[fmi], result.stderr
    # Each error status has its message, logged at status error (3) by the slave.
    refusals = [line for line in result.stderr.splitlines() if " 3 logStatusError: " in line]
    assert len(refusals) == sum(status == ERROR for _, status in EXPECTED[fmi]), result.stderr
