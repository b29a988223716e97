"""The whole closed loop in C: tools/fmi_host/fmi2_loop_host.c and fmi3_loop_host.c.

Each host loads the native plant and the native controller (both C, generated from
the Python model and control law) and runs the demo experiment of
``cosim.system.closed_loop_system`` (its parameter values on the command line), with
no Python anywhere: a clean environment, ``PATH=/usr/bin:/bin`` only.

Oracles:

- the project's system master (:func:`cosim.system.run_system`) on the same FMUs with
  the same coupling: on linux64 the host's CSV (``%.17g``, which reads back exactly)
  is the master's run bit for bit, in both couplings and both FMI versions: the same
  binaries make the same calls in the same order;
- the linux64 host's run, for the other platforms' binaries in their own hosts
  (zig-built, tools/fmi_host/build_hosts.py): x86_64-windows under wine (FMI 2.0
  ``win64`` and FMI 3.0 ``x86_64-windows``) and aarch64-linux under qemu (FMI 3.0:
  the FMI 2.0 FMUs have no aarch64 binary).

Tolerance of the other platforms (:data:`PLATFORM_RTOL`).  The C is the same and built
with ``-ffp-contract=off``; aarch64's glibc gives the same bits as x86_64's.  The
Windows C runtime's sin/cos may differ from glibc's in the last ulp (a few states of
the plant alone differ by <= 4.4e-16 under wine); the closed loop is stable (it damps
such a difference) but the SMC's sign and saturation switch on it.
"""

from __future__ import annotations

import importlib.util
import io
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from contract import SMC_COLUMNS as COLUMNS
from numpy.testing import assert_array_equal

from cosim.config import make_scenario
from cosim.system import CONTROLLER_FMU, PLANT_FMU, closed_loop_system, run_system

ROOT = Path(__file__).resolve().parents[2]
HOSTS_DIR = ROOT / "tools" / "fmi_host"
NATIVE = {2: ROOT / "build" / "native", 3: ROOT / "build" / "native" / "fmi3"}
COUPLINGS = ("gauss-seidel", "jacobi")
AARCH64_SYSROOT = Path("/usr/aarch64-linux-gnu")
INSTALL = "apt-get install wine64 qemu-user-static libc6-arm64-cross"
# Other platforms against linux64, relative to each column's range over the run
# (module docstring).  Measured: aarch64 0 (the same bytes); wine 2.3e-15
# (Gauss-Seidel) and 9.4e-15 (Jacobi), in d_hat and kappa (the RBF network's exp:
# d_hat differs by one ulp at t = 0 already), the states by <= 9e-16 of their ranges.
# 1e-12 leaves room for another C library's last ulps, amplified a little through the
# loop; a wrong exchange, a missed step or another control law differ by far more.
PLATFORM_RTOL = 1e-12
EXIT_USAGE = 2
TIMEOUT = 600  # [s] a host run under an emulator, and zig's first Windows build


def _build_hosts_module():
    spec = importlib.util.spec_from_file_location("build_hosts", HOSTS_DIR / "build_hosts.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def version(request) -> int:
    return request.param


@pytest.fixture(scope="module")
def fmus(version, tmp_path_factory) -> Path:
    """A folder with the two native FMUs of ``version`` (for the master) and each
    extracted beside it (for the host)."""
    folder = tmp_path_factory.mktemp(f"native{version}")
    for name in (PLANT_FMU, CONTROLLER_FMU):
        fmu = NATIVE[version] / name
        if not fmu.is_file():
            pytest.skip(f"{fmu} not built: run 'make fmu'")
        shutil.copy(fmu, folder / name)
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder / name.removesuffix(".fmu"))
    return folder


def _arguments(fmus: Path) -> list[str]:
    """PLANT_DIR CONTROLLER_DIR STEP N_STEPS and the demo's parameter values."""
    desc = closed_loop_system(make_scenario("demo"))
    n = round((desc.stop_time - desc.start_time) / desc.step)
    values = [
        f"{c.name}.{name}={value!r}"
        for c in desc.components
        for name, value in c.parameters.items()
    ]
    return [
        str(fmus / PLANT_FMU.removesuffix(".fmu")),
        str(fmus / CONTROLLER_FMU.removesuffix(".fmu")),
        repr(desc.step),
        str(n),
        *values,
    ]


def _host_name(version: int) -> str:
    return f"fmi{version}_loop_host"


@pytest.fixture(scope="module")
def linux_host(version, tmp_path_factory) -> Path:
    gcc = shutil.which("gcc")
    if gcc is None or not sys.platform.startswith("linux"):
        pytest.skip("gcc on Linux is needed for the reference host")
    exe = tmp_path_factory.mktemp("linux") / _host_name(version)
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
            str(HOSTS_DIR / f"{_host_name(version)}.c"),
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


def _run(argv, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(a) for a in argv],
        capture_output=True,
        text=True,
        env={"PATH": "/usr/bin:/bin", **kw.pop("env", {})},
        timeout=TIMEOUT,
        **kw,
    )


def _frame(p: subprocess.CompletedProcess) -> pd.DataFrame:
    assert p.returncode == 0, p.stderr
    return pd.read_csv(io.StringIO(p.stdout))


@pytest.fixture(scope="module")
def linux_runs(linux_host, fmus) -> dict:
    flags = {"gauss-seidel": [], "jacobi": ["--jacobi"]}
    return {c: _frame(_run([linux_host, *flags[c], *_arguments(fmus)])) for c in COUPLINGS}


@pytest.mark.parametrize("coupling", COUPLINGS)
def test_the_c_loop_is_the_masters_run_bit_for_bit(version, fmus, linux_runs, coupling):
    host = linux_runs[coupling]
    master = run_system(
        closed_loop_system(make_scenario("demo")), fmus, coupling, log=lambda *a: None
    ).frame
    assert list(host.columns) == list(COLUMNS) == list(master.columns)
    assert_array_equal(host.to_numpy(), master.to_numpy())
    # The demo is stabilised: upright within 1 degree over the last second.
    assert np.all(np.abs(host["theta2"].to_numpy()[-100:]) < np.radians(1.0))
    assert np.abs(host["tau"]).max() > 0.1


def _same_within_range(got: pd.DataFrame, reference: pd.DataFrame) -> float:
    """The largest difference relative to each column's range; asserts the columns."""
    assert list(got.columns) == list(reference.columns) and len(got) == len(reference)
    g, r = got.to_numpy(), reference.to_numpy()
    scale = np.ptp(r, axis=0)
    scale[scale == 0] = 1.0
    return float(np.max(np.abs(g - r) / scale))


def _cross_host(version: int, target: str, folder: Path) -> Path:
    if importlib.util.find_spec("ziglang") is None:
        pytest.skip("ziglang is not installed (pip install ziglang): no cross compiler")
    try:
        return _build_hosts_module().build_host(_host_name(version), target, folder, TIMEOUT)
    except subprocess.CalledProcessError as exc:
        pytest.fail(f"zig cc -target {target} failed:\n{exc.stderr}")


def _wine() -> str | None:
    for name in ("wine64", "wine"):
        if shutil.which(name):
            return shutil.which(name)
    return "/usr/lib/wine/wine64" if Path("/usr/lib/wine/wine64").is_file() else None


@pytest.mark.slow
@pytest.mark.parametrize("coupling", COUPLINGS)
def test_the_windows_binaries_in_the_windows_host_under_wine(
    version, fmus, linux_runs, coupling, tmp_path_factory
):
    wine = _wine()
    if wine is None:
        pytest.skip(f"wine is not installed: {INSTALL}")
    exe = _cross_host(version, "x86_64-windows-gnu", tmp_path_factory.mktemp("win"))
    flags = ["--jacobi"] if coupling == "jacobi" else []
    env = {"WINEDEBUG": "-all", "HOME": os.environ.get("HOME", "/root")}
    got = _frame(_run([wine, exe, *flags, *_arguments(fmus)], env=env))
    assert _same_within_range(got, linux_runs[coupling]) <= PLATFORM_RTOL


@pytest.mark.slow
@pytest.mark.parametrize("coupling", COUPLINGS)
def test_the_aarch64_binaries_in_the_aarch64_host_under_qemu(
    version, fmus, linux_runs, coupling, tmp_path_factory
):
    qemu = shutil.which("qemu-aarch64-static")
    if qemu is None or not (AARCH64_SYSROOT / "lib" / "ld-linux-aarch64.so.1").exists():
        pytest.skip(f"qemu-aarch64-static or the aarch64 C library is missing: {INSTALL}")
    exe = _cross_host(version, "aarch64-linux-gnu", tmp_path_factory.mktemp("arm"))
    flags = ["--jacobi"] if coupling == "jacobi" else []
    p = _run([qemu, "-L", AARCH64_SYSROOT, exe, *flags, *_arguments(fmus)])
    if version == 2:
        # The FMI 2.0 FMUs have no aarch64 binary: the host says so, exit status 3.
        assert p.returncode == 3 and "no platform" in p.stderr, p.stderr
        return
    got = _frame(p)
    assert _same_within_range(got, linux_runs[coupling]) <= PLATFORM_RTOL


@pytest.mark.parametrize(
    "arg, message",
    [
        ("controller.nope=1", "the FMU has no variable nope"),
        ("controller.variant=1.5", "controller.variant: not a 32-bit integer: 1.5"),
        ("plant.m2=abc", "plant.m2: not a number or +-inf: abc"),
        ("plant.tau_applied=1", "variable tau_applied has causality output"),
        ("motor.k=1", "expected plant.NAME=VALUE or controller.NAME=VALUE, got motor.k=1"),
    ],
)
def test_bad_start_values_are_a_one_line_error_before_the_loop_runs(
    version, linux_host, fmus, arg, message
):
    p = _run([linux_host, *_arguments(fmus)[:4], arg])
    assert p.returncode == EXIT_USAGE and message in p.stderr, p.stderr
    assert p.stdout == ""
