"""The native FMUs' Windows and aarch64 binaries, in the native hosts, against Linux x86_64.

The native edition (plain C, no Python) ships binaries for several platforms:
build/native/FurutaPendulum.fmu (FMI 2.0: linux64, win64, darwin64) and
build/native/fmi3/FurutaPendulum.fmu (FMI 3.0: x86_64-linux, aarch64-linux,
x86_64-windows, ...).  tools/fmi_host/fmi2_host.c and fmi3_host.c are cross-built
with zig (tools/fmi_host/build_hosts.py) and run:

* the x86_64-windows host on the Windows binary under wine,
* the aarch64-linux host on the aarch64 binary under qemu-aarch64 (FMI 3.0 only:
  the FMI 2.0 FMU has no aarch64 binary, and the host must say so and exit 3),

and their CSVs are compared with the gcc-built Linux host on the linux binary, for an
open loop (1000 steps of 0.01 s, a seeded random torque table) and a closed loop (the
hosts' own C state feedback, --gains).  The unknown-value-reference probe must get an
error status on every platform.

Tolerances.  The model code is the same C, but each binary is compiled by another
compiler and calls its own libm (glibc x86_64, glibc aarch64, the Windows CRT) whose
sin/cos may differ in the last ulp; an open-loop pendulum amplifies such a difference
from step to step.  So: over the first second (100 steps) each output agrees with the
Linux one within 1e-12 of that output's range over the run (a few ulps, amplified a
little), and over the whole 10 s within 1e-9 of its range.  A wrong VR, a missed step,
a mis-read torque or a platform that computes something else differs by far more.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from furuta_model import PendulumParameters

from controllers.lqr import design_gain

ROOT = Path(__file__).resolve().parents[2]
HOSTS_DIR = ROOT / "tools" / "fmi_host"
NATIVE_FMUS = {
    2: ROOT / "build" / "native" / "FurutaPendulum.fmu",
    3: ROOT / "build" / "native" / "fmi3" / "FurutaPendulum.fmu",
}
INSTALL = "apt-get install wine64 qemu-user-static libc6-arm64-cross"
AARCH64_SYSROOT = Path("/usr/aarch64-linux-gnu")
SEED = 20261217
STEP, N_STEPS = 0.01, 1000
EARLY_STEPS = 100  # the first second
EARLY_RTOL, RUN_RTOL = 1e-12, 1e-9  # of each output's range (module docstring)
# The LQR gain of the default pendulum at h = 0.01 s (the master's own design): the
# upright equilibrium is stable in closed loop from CLOSED_LOOP_START.
GAINS = design_gain(PendulumParameters(), 0.01)
START = ["m2=0.3", "c1=0.01", "theta1_0=0.1", "theta2_0=0.3", "omega1_0=-0.5", "omega2_0=1.0"]
# Inside the LQR's basin: the closed loop brings the pendulum upright and the base back.
CLOSED_LOOP_START = ["theta1_0=0.2", "theta2_0=0.1", "omega2_0=0.2"]
EXIT_LOAD = 3
TIMEOUT = 300  # [s] a host run under an emulator; it takes a few seconds


def _build_hosts_module():
    spec = importlib.util.spec_from_file_location("build_hosts", HOSTS_DIR / "build_hosts.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _wine() -> str | None:
    for name in ("wine64", "wine"):
        if shutil.which(name):
            return shutil.which(name)
    return "/usr/lib/wine/wine64" if Path("/usr/lib/wine/wine64").is_file() else None


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def version(request) -> int:
    return request.param


@pytest.fixture(scope="module")
def fmu_dir(version, tmp_path_factory) -> Path:
    fmu = NATIVE_FMUS[version]
    if not fmu.is_file():
        pytest.skip(f"{fmu} not built: the native edition of the FMU is needed")
    folder = tmp_path_factory.mktemp(f"native{version}")
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    return folder


def _host(version: int) -> str:
    return f"fmi{version}_host"


@pytest.fixture(scope="module")
def linux_host(version, tmp_path_factory) -> Path:
    """The reference: the host built with gcc, as tests/packaging/test_native_host.py does."""
    gcc = shutil.which("gcc")
    if gcc is None or not sys.platform.startswith("linux"):
        pytest.skip("gcc on Linux is needed for the reference host")
    exe = tmp_path_factory.mktemp("linux") / _host(version)
    build = subprocess.run(
        [
            gcc,
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-O2",
            "-ffp-contract=off",
            "-I",
            str(_build_hosts_module().fmi_headers()),
            str(HOSTS_DIR / f"{_host(version)}.c"),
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


def _cross_host(version: int, target: str, folder: Path) -> Path:
    if importlib.util.find_spec("ziglang") is None:
        pytest.skip("ziglang is not installed (pip install ziglang): no cross compiler")
    try:
        return _build_hosts_module().build_host(_host(version), target, folder, TIMEOUT)
    except subprocess.CalledProcessError as exc:
        pytest.fail(f"zig cc -target {target} failed:\n{exc.stderr}")


@pytest.fixture(scope="module")
def windows(version, tmp_path_factory):
    """A runner of the x86_64-windows host under wine: run(args) -> CompletedProcess."""
    wine = _wine()
    if wine is None:
        pytest.skip(f"wine is not installed: {INSTALL}")
    exe = _cross_host(version, "x86_64-windows-gnu", tmp_path_factory.mktemp("win"))
    env = {**os.environ, "WINEDEBUG": "-all"}
    return lambda args: subprocess.run(
        [wine, str(exe), *map(str, args)], capture_output=True, text=True, env=env, timeout=TIMEOUT
    )


@pytest.fixture(scope="module")
def aarch64(version, tmp_path_factory):
    """A runner of the aarch64-linux host under qemu-aarch64-static."""
    qemu = shutil.which("qemu-aarch64-static")
    if qemu is None or not (AARCH64_SYSROOT / "lib" / "ld-linux-aarch64.so.1").exists():
        pytest.skip(f"qemu-aarch64-static or the aarch64 C library is missing: {INSTALL}")
    exe = _cross_host(version, "aarch64-linux-gnu", tmp_path_factory.mktemp("arm"))
    return lambda args: subprocess.run(
        [qemu, "-L", str(AARCH64_SYSROOT), str(exe), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )


def _linux(host: Path, args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(host), *map(str, args)],
        capture_output=True,
        text=True,
        env={"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"},
        timeout=TIMEOUT,
    )


@pytest.fixture(scope="module")
def torque_file(tmp_path_factory) -> Path:
    """N_STEPS seeded random torques [N.m], decimal (Windows' C library reads no %a)."""
    taus = np.random.default_rng(SEED).uniform(-0.3, 0.3, size=N_STEPS)
    path = tmp_path_factory.mktemp("tau") / "tau.txt"
    path.write_text("".join(f"{float(t)!r}\n" for t in taus))
    return path


def _scenarios(fmu_dir: Path, torque_file: Path) -> dict[str, list]:
    return {
        "open loop": [fmu_dir, STEP, N_STEPS, torque_file, *START],
        "closed loop": [
            "--gains",
            ",".join(map(repr, GAINS)),
            fmu_dir,
            STEP,
            N_STEPS,
            0.0,
            *CLOSED_LOOP_START,
        ],
    }


def _csv(result: subprocess.CompletedProcess) -> np.ndarray:
    assert result.returncode == 0, result.stderr[-3000:]
    lines = result.stdout.splitlines()
    assert lines[0] == '"time","theta1","theta2","omega1","omega2"'
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    assert rows.shape == (N_STEPS + 1, 5)
    return rows


def _assert_agree(got: np.ndarray, reference: np.ndarray, what: str) -> None:
    assert np.array_equal(got[:, 0], reference[:, 0]), f"{what}: communication points differ"
    span = np.ptp(reference[:, 1:], axis=0)
    span[span == 0] = 1.0
    error = np.abs(got[:, 1:] - reference[:, 1:]) / span
    early = error[: EARLY_STEPS + 1].max()
    assert early <= EARLY_RTOL, f"{what}: first second differs by {early:.3g} of the range"
    assert error.max() <= RUN_RTOL, f"{what}: 10 s differ by {error.max():.3g} of the range"


def _compare(run, linux_host, fmu_dir, torque_file, platform: str) -> None:
    for name, args in _scenarios(fmu_dir, torque_file).items():
        reference = _csv(_linux(linux_host, args))
        _assert_agree(_csv(run(args)), reference, f"{platform}, {name}")


def test_the_windows_binary_under_wine_equals_linux(fmu_dir, linux_host, torque_file, windows):
    _compare(windows, linux_host, fmu_dir, torque_file, "x86_64-windows under wine")


def test_the_aarch64_binary_under_qemu_equals_linux(
    version, fmu_dir, linux_host, torque_file, aarch64
):
    if version == 2:  # FMI 2.0 names no aarch64 platform; the native FMU has none
        result = aarch64([fmu_dir, STEP, 10, 0.0])
        assert result.returncode == EXIT_LOAD, result.stderr
        assert "no platform aarch64-linux in it" in result.stderr
        return
    _compare(aarch64, linux_host, fmu_dir, torque_file, "aarch64-linux under qemu")


@pytest.mark.parametrize("platform", ["linux", "windows", "aarch64"])
def test_an_unknown_value_reference_is_an_error_on_every_platform(
    version, fmu_dir, platform, request
):
    """fmi2GetReal / fmi3GetFloat64 of value reference 999999 returns error (3)."""
    if platform == "linux":
        host = request.getfixturevalue("linux_host")
        result = _linux(host, ["--probe-unknown-vr", fmu_dir])
    else:
        result = request.getfixturevalue(platform)(["--probe-unknown-vr", fmu_dir])
        if platform == "aarch64" and version == 2:  # no binary: refused before any call
            assert result.returncode == EXIT_LOAD, result.stderr
            return
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.strip() == "probe vr 999999 error 3", result.stdout


# -- the hosts themselves, on the pythonfmu FMUs of build/ (Linux, now) ----------------

PYTHONFMU_FMUS = {
    2: ROOT / "build" / "FurutaPendulum.fmu",
    3: ROOT / "build" / "fmi3" / "FurutaPendulum.fmu",
}


@pytest.fixture(scope="module")
def pythonfmu_runs(tmp_path_factory):
    """run(version, args): the gcc-built host of that FMI version on the extracted
    pythonfmu FMU of build/ (FMU_DIR is the placeholder string "FMU" in args)."""
    gcc = shutil.which("gcc")
    if gcc is None or not sys.platform.startswith("linux"):
        pytest.skip("gcc on Linux is needed for the hosts")
    hosts, folders = {}, {}
    for v, fmu in PYTHONFMU_FMUS.items():
        if not fmu.is_file():
            pytest.skip(f"{fmu} not built: run 'make fmu'")
        folders[v] = tmp_path_factory.mktemp(f"pythonfmu{v}")
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folders[v])
        hosts[v] = folders[v] / _host(v)
        build = subprocess.run(
            [
                gcc,
                "-std=c99",
                "-Wall",
                "-Wextra",
                "-Werror",
                "-O2",
                "-ffp-contract=off",
                "-I",
                str(_build_hosts_module().fmi_headers()),
                str(HOSTS_DIR / f"{_host(v)}.c"),
                "-o",
                str(hosts[v]),
                "-ldl",
            ],
            capture_output=True,
            text=True,
            timeout=TIMEOUT,
        )
        assert build.returncode == 0, build.stderr
    return lambda v, args: _linux(hosts[v], [folders[v] if a == "FMU" else a for a in args])


@pytest.mark.parametrize("scenario", ["open loop", "closed loop"])
def test_fmi3_host_prints_fmi2_hosts_bytes(pythonfmu_runs, torque_file, scenario):
    """The FMI 2.0 and 3.0 FMUs run the same slave code: the two hosts print the same CSV,
    byte for byte, open loop and in the hosts' own closed loop (which must settle)."""
    args = _scenarios("FMU", torque_file)[scenario]
    two, three = pythonfmu_runs(2, args), pythonfmu_runs(3, args)
    rows = _csv(three)
    assert three.stdout == two.stdout
    if scenario == "closed loop":
        assert np.abs(rows[-1, 1:]).max() < 1e-6  # the LQR brought the pendulum up


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_hosts_probe_and_reset_check_on_the_pythonfmu_fmus(pythonfmu_runs, fmi):
    result = pythonfmu_runs(fmi, ["--probe-unknown-vr", "FMU"])
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.strip() == "probe vr 999999 error 3"
    result = pythonfmu_runs(
        fmi,
        [
            "--reset-check",
            "--gains",
            ",".join(map(repr, GAINS)),
            "FMU",
            STEP,
            100,
            0.0,
            *CLOSED_LOOP_START,
        ],
    )
    assert result.returncode == 0, result.stderr
