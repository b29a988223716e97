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

ROOT = Path(__file__).resolve().parents[2]
HOST_SOURCE = ROOT / "tools" / "fmi_host" / "status_host.c"
TIMEOUT = 120  # safety net of one host run [s]; it takes about a second
OK, ERROR = 0, 3  # fmi2OK/fmi3OK, fmi2Error/fmi3Error

#: Each call of the host's sequence and the status FMI requires of it.
EXPECTED = {
    2: [
        ("setupExperiment", OK),
        ("getReal(unknown)", ERROR),
        ("setReal(unknown)", ERROR),
        ("enterInitializationMode", OK),
        ("exitInitializationMode", OK),
        ("setReal(fixed parameter)", ERROR),
        ("getReal(output)", OK),
        ("setReal(tau = NaN)", OK),
        ("doStep(after NaN)", ERROR),
        ("doStep(h = 0)", ERROR),
        ("setReal(tau = 0)", OK),
        ("doStep", OK),
        ("getReal(output)", OK),
        ("terminate", OK),
    ],
    3: [
        ("getFloat64(unknown)", ERROR),
        ("setFloat64(unknown)", ERROR),
        ("enterInitializationMode", OK),
        ("exitInitializationMode", OK),
        ("setFloat64(fixed parameter)", ERROR),
        ("getFloat64(output)", OK),
        ("setFloat64(tau = NaN)", OK),
        ("doStep(after NaN)", ERROR),
        ("doStep(h = 0)", ERROR),
        ("setFloat64(tau = 0)", OK),
        ("doStep", OK),
        ("getFloat64(output)", OK),
        ("terminate", OK),
    ],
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
    build = subprocess.run(
        [
            gcc,
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-O2",
            f"-DFMI_VERSION={version}",
            "-I",
            str(Path(fmpy.__file__).parent / "c-code"),
            str(HOST_SOURCE),
            "-o",
            str(exe),
            "-ldl",
        ],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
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
    result = subprocess.run(
        [str(exe), *args],
        capture_output=True,
        text=True,
        env={"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"},
        timeout=TIMEOUT,
    )
    assert result.returncode == 0, result.stderr
    calls = [
        (line.rsplit(" ", 1)[0], int(line.rsplit(" ", 1)[1])) for line in result.stdout.splitlines()
    ]
    assert calls == EXPECTED[fmi], result.stderr
    # Each error status has its message, logged at status error (3) by the slave.
    refusals = [line for line in result.stderr.splitlines() if " 3 logStatusError: " in line]
    assert len(refusals) == sum(status == ERROR for _, status in EXPECTED[fmi]), result.stderr


# -- forbidden orders, under valgrind --------------------------------------------------

MISUSE_SOURCE = ROOT / "tools" / "fmi_host" / "misuse_host.c"
VALGRIND_TIMEOUT = 600  # safety net [s]; memcheck of an embedded CPython runs ~10 s here
#: The calls of misuse_host.c and the status FMI 2.0 requires (or allows) of each.
MISUSE_EXPECTED = [
    ("getReal(NULL component)", "3"),
    ("doStep(NULL component)", "3"),
    ("freeInstance(NULL) returned", "0"),
    ("instantiate(a)", "instance"),
    ("doStep(before initialization)", "3"),
    ("getReal(nvr = 0, NULL arrays)", "0"),
    ("setReal(nvr = 0, NULL arrays)", "0"),
    ("setReal(unknown)", "3"),
    ("setupExperiment(a)", "0"),
    ("enterInitializationMode(a)", "0"),
    ("exitInitializationMode(a)", "0"),
    ("exitInitializationMode(again)", "3"),
    ("setReal(tau)", "0"),
    ("doStep", "0"),
    ("reset(mid-run)", "0"),
    ("setupExperiment(a after reset)", "0"),
    ("enterInitializationMode(a after reset)", "0"),
    ("exitInitializationMode(a after reset)", "0"),
    ("doStep(after reset)", "0"),
    ("getReal(after reset)", "0"),
    ("getFMUstate(a)", "0"),
    ("terminate", "0"),
    ("getReal(after terminate)", "0"),  # allowed in state terminated
    ("doStep(after terminate)", "3"),
    ("instantiate(b)", "instance"),
    ("setupExperiment(b)", "0"),
    ("enterInitializationMode(b)", "0"),
    ("exitInitializationMode(b)", "0"),
    # Another instance's state of the same FMU is a valid state of this model: taken,
    # with its time (0.01 s), so that a step from 0 s is then refused.
    ("setFMUstate(b, a's state)", "0"),
    ("doStep(b)", "3"),
    ("freeFMUstate(a's state)", "0"),
    ("instantiate(c after a was freed)", "instance"),
    ("setupExperiment(c)", "0"),
    ("enterInitializationMode(c)", "0"),
    ("exitInitializationMode(c)", "0"),
    ("doStep(c)", "0"),
    ("terminate(b)", "0"),
    ("terminate(c)", "0"),
]


MISUSE_SOURCE3 = ROOT / "tools" / "fmi_host" / "misuse_host3.c"
#: The calls of misuse_host3.c (the same sequence in FMI 3.0: no setupExperiment, the
#: start time given to enterInitializationMode) and the status FMI 3.0 requires of each.
MISUSE_EXPECTED3 = [
    (
        name.replace("getReal", "getFloat64")
        .replace("setReal", "setFloat64")
        .replace("(tau)", "(input)")
        .replace("FMUstate", "FMUState")
        .replace("NULL component", "NULL instance"),
        status,
    )
    for name, status in MISUSE_EXPECTED
    if not name.startswith("setupExperiment")
]

#: The FMUs of the misuse sequence: (FMU, host source, an input, an output, expected).
MISUSE_FMUS = {
    "plant": (
        ROOT / "build" / "FurutaPendulum.fmu",
        MISUSE_SOURCE,
        "tau",
        "theta1",
        MISUSE_EXPECTED,
    ),
    "controller": (
        ROOT / "build" / "SmcAnnController.fmu",
        MISUSE_SOURCE,
        "theta1",
        "tau",
        MISUSE_EXPECTED,
    ),
    "fmi3 plant": (
        ROOT / "build" / "fmi3" / "FurutaPendulum.fmu",
        MISUSE_SOURCE3,
        "tau",
        "theta1",
        MISUSE_EXPECTED3,
    ),
}


@pytest.fixture(scope="module", params=sorted(MISUSE_FMUS))
def misuse_run(request, tmp_path_factory):
    """The misuse host's run under valgrind's memcheck, for each FMU:
    (returncode, stdout, stderr, the expected calls)."""
    fmu, source, input_name, output_name, expected = MISUSE_FMUS[request.param]
    if not fmu.is_file():
        pytest.skip(f"{fmu} not built: run 'make fmu'")
    valgrind, gcc = shutil.which("valgrind"), shutil.which("gcc")
    if valgrind is None or gcc is None:
        pytest.skip("valgrind and gcc are needed for the misuse sequence")
    import fmpy

    folder = tmp_path_factory.mktemp("misuse")
    exe = folder / source.stem
    build = subprocess.run(
        [
            gcc,
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-O2",
            "-I",
            str(Path(fmpy.__file__).parent / "c-code"),
            str(source),
            "-o",
            str(exe),
            "-ldl",
        ],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert build.returncode == 0, build.stderr
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder / "fmu")
    root = ET.parse(folder / "fmu" / "modelDescription.xml").getroot()
    fmi3 = root.get("fmiVersion").startswith("3.")
    variables = root.find("ModelVariables") if fmi3 else root.iter("ScalarVariable")
    vr = {v.get("name"): v.get("valueReference") for v in variables}
    token = root.get("instantiationToken" if fmi3 else "guid")
    result = subprocess.run(
        [
            valgrind,
            "--error-exitcode=99",
            "--errors-for-leak-kinds=none",
            str(exe),
            str(folder / "fmu"),
            root.get("modelName"),
            token,
            vr[input_name],
            vr[output_name],
        ],
        capture_output=True,
        text=True,
        env={"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"},
        timeout=VALGRIND_TIMEOUT,
    )
    return result.returncode, result.stdout, result.stderr, expected


def _misuse_calls(stdout: str) -> list[tuple[str, str]]:
    return [tuple(line.rsplit(" ", 1)) for line in stdout.splitlines()]


def test_forbidden_orders_get_errors_and_valgrind_finds_no_error(misuse_run):
    returncode, stdout, stderr, expected = misuse_run
    assert returncode == 0, stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in stderr, stderr[-3000:]
    calls = _misuse_calls(stdout)
    assert [name for name, _ in calls] == [name for name, _ in expected]
    for (name, got), (_, want) in zip(calls, expected):
        assert got == want, (name, got, want)
    # Each error of an instance comes with its message (a NULL component has no logger).
    assert stderr.count(" 3 logStatusError: ") == sum(
        got == "3" for name, got in calls if "NULL" not in name
    )
