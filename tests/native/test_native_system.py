"""The native closed-loop system: both native FMUs as SSP and OSP, with no Python in the loop.

``build/native/FurutaClosedLoop.ssp`` and ``build/native/FurutaClosedLoop/`` hold the
native plant and the native controller (FMI 2.0 Co-Simulation, C generated from the
Python model and control law), with the parameter set of the pythonfmu system.

Oracles:

- the pythonfmu system ``build/FurutaClosedLoop.ssp`` run by the same master: the
  native SSP must write the same CSV bytes, in both couplings (the native FMUs are
  bit-identical to the pythonfmu ones);
- ecos's command line (tests/cosim/test_ecos.py's engine and tolerance) and libcosim
  (tests/cosim/test_system.py's engine and tolerance), each run where no libpython can be
  found: a private mount namespace binds ``/dev/null`` over every libpython of the
  machine (as tests/packaging/test_native_host.py hides them).  That the hiding works is itself
  checked: the pythonfmu system fails in the same environment.  libcosim is reached
  through libcosimpy, a ctypes binding, run by the statically linked ``/usr/bin/python3``
  (an interpreter without a libpython); the test also reads that process's own memory
  map, which must hold the two native FMU binaries and no libpython.
"""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from contract import SMC_COLUMNS as COLUMNS
from numpy.testing import assert_allclose
from test_ecos import ECOS_CSV_ATOL
from test_system import LIBCOSIM_ATOL

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build"
NATIVE = BUILD / "native"
SSP = {"python": BUILD / "FurutaClosedLoop.ssp", "native": NATIVE / "FurutaClosedLoop.ssp"}
OSP = {
    "python": BUILD / "FurutaClosedLoop" / "OspSystemStructure.xml",
    "native": NATIVE / "FurutaClosedLoop" / "OspSystemStructure.xml",
}
STATES = ("theta1", "theta2", "omega1", "omega2")
CONTROLLER_OUTPUTS = ("tau", "s", "d_hat", "kappa")
STEP, N_STEPS = 0.01, 1000
# A run is an interpreter start-up plus 1000 steps of two FMUs: seconds.
TIMEOUT = 300
# The statically linked interpreter that drives libcosimpy without any libpython.
STATIC_PYTHON = Path("/usr/bin/python3")


def _need(path: Path) -> Path:
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu'")
    return path


def _master(ssp: Path, coupling: str, out: Path) -> bytes:
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim",
            "run",
            "--system",
            str(ssp),
            "--coupling",
            coupling,
            "--out",
            str(out),
        ],
        cwd=out.parent,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert p.returncode == 0, p.stderr
    return out.read_bytes()


# -- 1. the files ---------------------------------------------------------------------


def test_the_native_system_holds_the_native_fmus_and_the_python_ones_parameter_set(tmp_path):
    """The same system read back (components, parameter values, connections, experiment;
    the SSD differs only in the units the FMUs define), the FMUs under resources/ are the
    native edition's files, byte for byte, the OSP folder holds the same FMUs and values;
    no FMU has a Python source in it."""
    from cosim.system import read_ssp

    native, python = _need(SSP["native"]), _need(SSP["python"])
    assert read_ssp(native, tmp_path / "n") == read_ssp(python, tmp_path / "p")
    with zipfile.ZipFile(native) as n, zipfile.ZipFile(python) as p:
        for fmu in ("FurutaPendulum.fmu", "SmcAnnController.fmu"):
            data = n.read(f"resources/{fmu}")
            assert data == (NATIVE / fmu).read_bytes(), fmu
            assert data == (OSP["native"].parent / fmu).read_bytes(), fmu
            assert data != p.read(f"resources/{fmu}"), fmu
            with zipfile.ZipFile(NATIVE / fmu) as z:
                names = z.namelist()
            assert not [m for m in names if m.endswith(".py")], (fmu, names)
            assert "binaries/linux64/" + fmu.replace(".fmu", ".so") in names
    assert OSP["native"].read_bytes() == _need(OSP["python"]).read_bytes()


# -- 2. the master ---------------------------------------------------------------------


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_run_system_writes_the_python_systems_csv_bytes(coupling, tmp_path):
    native = _master(_need(SSP["native"]), coupling, tmp_path / "native.csv")
    python = _master(_need(SSP["python"]), coupling, tmp_path / "python.csv")
    assert native == python
    frame = pd.read_csv(tmp_path / "native.csv")
    assert list(frame.columns) == list(COLUMNS) and len(frame) == N_STEPS + 1
    assert np.ptp(frame["theta2"]) > 0.1  # the loop moved the pendulum


# -- 3. no libpython to be found ----------------------------------------------------------


def _wheel_file(distribution: str, name: str, parent: str | None = None) -> Path:
    try:
        files = metadata.files(distribution) or []
    except metadata.PackageNotFoundError:
        pytest.skip(f"{distribution} is not installed (a test extra: make test installs it)")
    for entry in files:
        if entry.name == name and (parent is None or entry.parent.name == parent):
            return Path(entry.locate()).resolve()
    pytest.skip(f"{distribution} has no file {name} on this platform")


def _all_libpythons() -> list[str]:
    """Every libpython3.x shared library the dynamic loader could find (ld.so.cache),
    those under ~/.pyenv, and this interpreter's own."""
    listing = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True).stdout
    paths = {
        line.split("=>")[1].strip()
        for line in listing.splitlines()
        if "=>" in line and "libpython3" in line
    }
    paths |= {str(p) for p in Path.home().glob(".pyenv/versions/*/lib/libpython3*.so*")}
    if sysconfig.get_config_var("Py_ENABLE_SHARED"):
        libdir = Path(sysconfig.get_config_var("LIBDIR"))
        paths |= {str(p) for p in libdir.glob("libpython3*.so*")}
    return sorted({str(Path(p).resolve()) for p in paths if Path(p).exists()})


@pytest.fixture(scope="module")
def no_libpython():
    """``run(argv, cwd, env)``: argv in a private mount namespace where /dev/null is bound
    over every libpython of the machine, with only ``env``."""
    if not sys.platform.startswith("linux"):
        pytest.skip("the mount namespace that hides the libpythons is Linux's")
    unshare = shutil.which("unshare")
    if unshare is None or subprocess.run([unshare, "-m", "true"]).returncode != 0:
        pytest.skip("unshare -m is not available: cannot hide the installed libpythons")
    libpythons = _all_libpythons()
    assert libpythons, "no libpython found to hide"
    hide = "; ".join(f"mount --bind /dev/null {p}" for p in libpythons)

    def run(argv, cwd: Path, env: dict) -> subprocess.CompletedProcess:
        script = f'{hide}; exec "$@"'
        return subprocess.run(
            [unshare, "-m", "sh", "-c", script, "sh", *map(str, argv)],
            cwd=cwd,
            env=env,
            capture_output=True,
            text=True,
            timeout=TIMEOUT,
        )

    return run


@pytest.fixture(scope="module")
def ecos_env():
    if not sys.platform.startswith("linux"):
        pytest.skip("ecos's wheel here is Linux's")
    ecos = _wheel_file("ecospy", "ecos", parent="Scripts")
    tbb_lib = _wheel_file("tbb", "libtbb.so.12").parent
    return ecos, {"PATH": "/usr/bin:/bin", "LD_LIBRARY_PATH": str(tbb_lib)}


def _ecos(no_libpython, ecos_env, ssp: Path, cwd: Path) -> subprocess.CompletedProcess:
    ecos, env = ecos_env
    return no_libpython(
        [
            ecos,
            "simulate",
            "--path",
            ssp,
            "--stopTime",
            "10",
            "--stepSize",
            STEP,
            "--parameterSet",
            "demo",
            "--logLevel",
            "warn",
        ],
        cwd,
        env,
    )


@pytest.mark.slow
def test_ecos_runs_the_native_ssp_where_no_libpython_can_be_found(no_libpython, ecos_env, tmp_path):
    """ecos stabilises the demo with the native system and gives the Jacobi master's
    states to its 6 decimals; the pythonfmu system fails in the same environment."""
    p = _ecos(no_libpython, ecos_env, _need(SSP["native"]), tmp_path)
    assert p.returncode == 0, f"ecos exit status {p.returncode}\n{p.stdout}\n{p.stderr}"
    e = pd.read_csv(tmp_path / "FurutaClosedLoop.csv", skipinitialspace=True)
    e.columns = [c.split("[")[0] for c in e.columns]
    assert len(e) == N_STEPS + 1 and e["plant::theta2"].iloc[0] == 0.2  # the demo set
    last_second = e["time"] >= 9.0
    assert np.all(np.abs(e.loc[last_second, "plant::theta2"]) < np.radians(1.0))
    assert abs(e["plant::theta1"].iloc[-1]) < 1e-3
    m = pd.read_csv(io.BytesIO(_master(SSP["native"], "jacobi", tmp_path / "jacobi.csv")))
    for name in STATES:
        assert_allclose(e[f"plant::{name}"], m[name], rtol=0, atol=ECOS_CSV_ATOL, err_msg=name)
    assert_allclose(e["plant::tau"], m["tau"], rtol=0, atol=ECOS_CSV_ATOL)
    # ecos reads the controller's outputs of t_k after setting x_k; the Jacobi master
    # reads them at t_{k+1}, before the exchange (tests/cosim/test_ecos.py).
    for name in CONTROLLER_OUTPUTS:
        assert_allclose(
            e[f"controller::{name}"][:-1], m[name][1:], rtol=0, atol=ECOS_CSV_ATOL, err_msg=name
        )
    # The control: the pythonfmu system cannot run there (its FMUs need a libpython).
    # ecos 0.7.2 then exits 0 all the same, with a CSV of zeros (it does not stop when
    # an FMU fails to instantiate): what shows the failure is that nothing moved.
    control = tmp_path / "control"
    control.mkdir()
    p = _ecos(no_libpython, ecos_env, _need(SSP["python"]), control)
    if p.returncode == 0:
        c = pd.read_csv(control / "FurutaClosedLoop.csv", skipinitialspace=True)
        c.columns = [name.split("[")[0] for name in c.columns]
        assert c["plant::theta2"].iloc[0] != 0.2, "the pythonfmu FMUs found a libpython"
        assert np.abs(c["controller::tau"]).max() == 0.0


# libcosim's last-value observer reads every variable of every slave, in initialization
# mode too, when the controller's tau is still NaN (both controller editions compute
# their outputs when initialization ends); the native plant, which has Model Exchange's
# der(...) variables, then refuses its derivatives and libcosim throws.  A time-series
# observer reads the five logged variables only, at t_0 .. t_{n-1}.
LIBCOSIM_SCRIPT = """
import json, sys
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

folder, n, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
log_output_level(CosimLogLevel.WARNING)
execution = CosimExecution.from_osp_config_file(folder)
observer = CosimObserver.create_time_series(buffer_size=n + 10)
execution.add_observer(observer)
plant = {i.name.decode(): i.index for i in execution.slave_infos()}["plant"]
vr = {v.name.decode(): v.reference for v in execution.slave_variables(plant)}
names = ("theta1", "theta2", "omega1", "omega2", "tau")
for name in names:
    observer.start_time_series(plant, vr[name], CosimVariableType.REAL)
if not execution.step(n):
    sys.exit("a step failed")
columns = {}
for name in names:
    times, steps, values = observer.time_series_real_samples(plant, vr[name], 0, n + 1)
    columns[name] = {"steps": steps, "values": values}
maps = [line.split()[-1] for line in open("/proc/self/maps") if "/" in line]
json.dump({"columns": columns, "maps": sorted(set(maps))}, open(out, "w"))
"""


def _static_python() -> Path:
    if not STATIC_PYTHON.is_file():
        pytest.skip(f"{STATIC_PYTHON} not found")
    ldd = subprocess.run(["ldd", str(STATIC_PYTHON)], capture_output=True, text=True).stdout
    if "libpython" in ldd:
        pytest.skip(
            f"{STATIC_PYTHON} is linked to a libpython: it cannot drive libcosimpy without one"
        )
    version = subprocess.run(
        [str(STATIC_PYTHON), "-c", "import sys; print(sys.version_info[:2])"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    return STATIC_PYTHON, version


@pytest.mark.slow
def test_libcosim_runs_the_native_osp_system_where_no_libpython_can_be_found(
    no_libpython, tmp_path
):
    """libcosim runs the native OSP system with libcosimpy on a Python that has no
    libpython, in the namespace where every libpython is hidden; the process maps the
    two native FMU binaries and no libpython; the run stabilises the demo and gives the
    Jacobi master's states and torque to LIBCOSIM_ATOL (tests/cosim/test_system.py)."""
    python, _ = _static_python()
    folder = _need(OSP["native"]).parent
    package = _wheel_file("libcosimpy", "libcosimc.so").parents[2]  # site-packages
    out = tmp_path / "libcosim.json"
    p = no_libpython(
        [
            python,
            "-I",
            "-c",
            f"import sys; sys.path.insert(0, {str(package)!r})\n" + LIBCOSIM_SCRIPT,
            folder,
            N_STEPS,
            out,
        ],
        tmp_path,
        {"PATH": "/usr/bin:/bin"},
    )
    assert p.returncode == 0, p.stdout + p.stderr
    got = json.loads(out.read_text())
    assert not [m for m in got["maps"] if "libpython" in m], got["maps"]
    loaded = [
        m
        for m in got["maps"]
        if m.endswith((".so",)) and Path(m).name in ("FurutaPendulum.so", "SmcAnnController.so")
    ]
    assert sorted(Path(m).name for m in loaded) == ["FurutaPendulum.so", "SmcAnnController.so"]
    columns = got["columns"]
    for name, column in columns.items():
        assert column["steps"] == list(range(N_STEPS)), name  # t_0 .. t_{n-1}
    lib = np.array([columns[name]["values"] for name in (*STATES, "tau")]).T
    assert lib[0, 1] == 0.2  # the demo's start
    assert np.all(np.abs(lib[-100:, 1]) < np.radians(1.0)) and abs(lib[-1, 0]) < 1e-3
    m = pd.read_csv(
        io.BytesIO(_master(SSP["native"], "jacobi", tmp_path / "jacobi.csv"))
    ).to_numpy()
    # The samples at t_k: the states of t_k, the Jacobi master's row k, and the plant's
    # input tau as it was before the exchange at t_k: the torque applied over
    # [t_{k-1}, t_k), the master's row k - 1 (at t_0 the NaN of initialization).
    assert_allclose(lib[:, :4], m[:N_STEPS, 1:5], rtol=0, atol=LIBCOSIM_ATOL)
    assert np.isnan(lib[0, 4])
    assert_allclose(lib[1:, 4], m[: N_STEPS - 1, 5], rtol=0, atol=LIBCOSIM_ATOL)
