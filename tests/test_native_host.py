"""The plant FMU in a native, non-Python host: tools/fmi_host/fmi2_host.c.

The C importer is compiled with gcc and loads the FMU's binary the way C tools
(OMSimulator, fmuCheck, Dymola) do.  A pythonfmu binary is not linked to libpython,
so the host runs with the interpreter's shared libpython preloaded (LD_PRELOAD) and
PYTHONHOME pinned to that interpreter, in an otherwise clean environment: no
PYTHONPATH, no VIRTUAL_ENV (the slave uses the standard library only).

Oracle: a second importer, fmpy, through cosim.plant.FmuPlant, on the same scenario.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cosim.plant import OUTPUT_NAMES, FmuPlant
from furuta_model import PendulumParameters, PendulumState, parameter_names

ROOT = Path(__file__).resolve().parents[1]
HOST_SOURCE = ROOT / "tools" / "fmi_host" / "fmi2_host.c"
# Both importers run the same slave code on the same interpreter build, so the
# states agree to the last bit; 1e-12 is the bound, kept as the assertion so
# that a different libm on another machine cannot turn an ulp into a failure.
SAME_CODE_RTOL = 1e-12
SEED = 20261213
# Host exit statuses (see the header of fmi2_host.c).
EXIT_FMI, EXIT_USAGE, EXIT_LOAD = 1, 2, 3
# A host run is a Python start-up plus a few hundred steps: well under a second.
TIMEOUT = 60


def _shared_libpython() -> Path | None:
    """The running interpreter's shared libpython, or None for a static build.

    INSTSONAME (libpython3.X.so.1.0) is the runtime file; the plain .so (LDLIBRARY) is
    only a development symlink (Debian: in libpython3.X-dev).
    """
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    libdir = Path(sysconfig.get_config_var("LIBDIR"))
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if name and ".so" in name and (libdir / name).is_file():
            return libdir / name
    return None


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    """fmi2_host compiled with gcc, against fmpy's copy of the FMI 2.0 headers."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not found: the native host cannot be compiled")
    if not sys.platform.startswith("linux"):
        pytest.skip("the native host loads binaries/linux64 and uses dlopen: Linux only")
    import fmpy

    headers = Path(fmpy.__file__).parent / "c-code"
    exe = tmp_path_factory.mktemp("host") / "fmi2_host"
    build = subprocess.run(
        [gcc, "-std=c99", "-Wall", "-Wextra", "-O2", "-I", str(headers), str(HOST_SOURCE),
         "-o", str(exe), "-ldl"], capture_output=True, text=True, timeout=TIMEOUT)
    assert build.returncode == 0, build.stderr
    return exe


@pytest.fixture(scope="module")
def fmu_dir(plant_fmu, tmp_path_factory) -> Path:
    """The plant FMU extracted, as a tool does before dlopen."""
    directory = tmp_path_factory.mktemp("fmu")
    with zipfile.ZipFile(plant_fmu) as z:
        z.extractall(directory)
    return directory


@pytest.fixture(scope="module")
def libpython() -> Path:
    path = _shared_libpython()
    if path is None:
        pytest.skip(f"{sys.executable} has no shared libpython (static build: "
                    "Py_ENABLE_SHARED = 0), so a C host cannot load a pythonfmu binary")
    return path


def _clean_env(**extra: str) -> dict[str, str]:
    """A user's shell without any Python set-up: no PYTHONPATH, no VIRTUAL_ENV."""
    return {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8", **extra}


def _preload_env(libpython: Path) -> dict[str, str]:
    # The README's recipe.  PYTHONHOME: pythonfmu 0.7 sets no program name, so the
    # embedded interpreter would take the standard library of the first python3 on
    # PATH, and /usr/bin/python3 may be another installation of the same version.
    return _clean_env(LD_PRELOAD=str(libpython), PYTHONHOME=sys.base_prefix)


def _run(host: Path, args, env) -> subprocess.CompletedProcess:
    return subprocess.run([str(host), *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=TIMEOUT)


def _scenario():
    """Non-default parameters and state, random torques: nothing the defaults hide."""
    params = PendulumParameters().with_values(m2=0.3, c1=0.01)
    x0 = PendulumState(0.1, 0.3, -0.5, 1.0)
    taus = np.random.default_rng(SEED).uniform(-0.3, 0.3, size=200)
    return params, x0, 0.01, taus


def _start_values(params: PendulumParameters, x0: PendulumState) -> list[str]:
    values = {**{n: getattr(params, n) for n in parameter_names()},
              **{f"{n}_0": v for n, v in zip(PendulumState._fields, x0)}}
    return [f"{name}={value!r}" for name, value in values.items()]


def _fmpy_outputs(plant_fmu: Path, params, x0, step, taus) -> np.ndarray:
    rows = []
    with FmuPlant(plant_fmu, log=lambda *msg: None) as plant:
        plant.initialize(params, x0)
        rows.append(plant.outputs())
        for k, tau in enumerate(taus):
            assert plant.do_step(k * step, step, float(tau))
            rows.append(plant.outputs())
    return np.array(rows)


def _host_csv(stdout: str) -> tuple[list[str], np.ndarray]:
    lines = stdout.splitlines()
    header = [h.strip('"') for h in lines[0].split(",")]
    return header, np.array([[float(x) for x in line.split(",")] for line in lines[1:]])


def _assert_clean_exit(result: subprocess.CompletedProcess) -> None:
    # A crash at exit (e.g. in Py_Finalize) shows as a negative status (signal) or
    # as CPython's fatal-error banner; the run itself must log no error.
    assert result.returncode == 0, result.stderr
    for sign in ("Fatal Python error", "Segmentation fault", "Traceback", "] error ",
                 "] fatal "):
        assert sign not in result.stderr, result.stderr


def test_native_host_equals_fmpy(host, fmu_dir, libpython, plant_fmu, tmp_path):
    params, x0, step, taus = _scenario()
    tau_file = tmp_path / "tau.txt"
    tau_file.write_text("".join(f"{float(t)!r}\n" for t in taus))
    result = _run(host, [fmu_dir, step, len(taus), tau_file, *_start_values(params, x0)],
                  _preload_env(libpython))
    _assert_clean_exit(result)
    header, rows = _host_csv(result.stdout)
    assert header == ["time", *OUTPUT_NAMES]
    assert rows.shape == (len(taus) + 1, 1 + len(OUTPUT_NAMES))
    # t_k = k h, printed round-trip exact.
    assert_allclose(rows[:, 0], np.arange(len(taus) + 1) * step, rtol=0, atol=0)
    expected = _fmpy_outputs(plant_fmu, params, x0, step, taus)
    assert_allclose(rows[:, 1:], expected, rtol=SAME_CODE_RTOL, atol=0)


def test_native_host_reset_replays_the_first_run(host, fmu_dir, libpython):
    """fmi2Reset and a new initialization give the first run again, bit for bit."""
    params, x0, step, _ = _scenario()
    result = _run(host, ["--reset-check", fmu_dir, step, 100, 0.05, *_start_values(params, x0)],
                  _preload_env(libpython))
    _assert_clean_exit(result)
    assert len(result.stdout.splitlines()) == 1 + 101


def test_native_host_reports_a_refused_initialization(host, fmu_dir, libpython):
    """The FMU's refusal reaches the C logger with its status, and the host says which
    call failed."""
    result = _run(host, [fmu_dir, 0.01, 10, 0.0, "m2=-1"], _preload_env(libpython))
    assert result.returncode == EXIT_FMI, result.stderr
    assert "[plant] error" in result.stderr
    assert "parameter m2 (pendulum mass) must be > 0" in result.stderr
    assert "fmi2DoStep (t = 0 s, h = 0.01 s) returned discard" in result.stderr


def test_without_preload_the_binary_does_not_load(host, fmu_dir, libpython):
    """What OMSimulator, fmuCheck & co. meet: a clear dlopen error, not a segfault."""
    result = _run(host, [fmu_dir, 0.01, 10, 0.0], _clean_env())
    assert result.returncode == EXIT_LOAD, result.stderr
    binary = fmu_dir / "binaries" / "linux64" / "FurutaPendulum.so"
    assert f"cannot load the FMU's binary: {binary}: undefined symbol: " in result.stderr
    assert "LD_PRELOAD" in result.stderr
    assert result.stdout == ""


def test_pythonhome_pins_the_interpreter_against_another_python3_on_path(
        host, fmu_dir, libpython, tmp_path):
    """pythonfmu 0.7 sets no program name: the embedded interpreter takes the standard
    library of the first python3 on PATH.  A decoy installation of the same version
    there breaks the start-up (this is what the README warns of); PYTHONHOME fixes it."""
    decoy = tmp_path / "decoy"
    (decoy / "bin").mkdir(parents=True)
    (decoy / "bin" / "python3").write_text("#!/bin/sh\n")
    (decoy / "bin" / "python3").chmod(0o755)
    stdlib = decoy / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    (stdlib / "lib-dynload").mkdir(parents=True)
    (stdlib / "os.py").write_text("")  # the landmark CPython looks for
    path = f"{decoy / 'bin'}:/usr/bin:/bin"
    args = [fmu_dir, 0.01, 10, 0.0]

    broken = _run(host, args, _clean_env(PATH=path, LD_PRELOAD=str(libpython)))
    assert broken.returncode != 0
    assert "Fatal Python error" in broken.stderr
    assert f"stdlib dir = '{stdlib}'" in broken.stderr

    pinned = _run(host, args, {**_preload_env(libpython), "PATH": path})
    _assert_clean_exit(pinned)
    assert len(pinned.stdout.splitlines()) == 1 + 11


@pytest.mark.parametrize("arg, message", [
    ("m3=1", "the FMU has no variable m3"),
    ("theta1=1", "variable theta1 has causality output and type Real"),
    ("m2=abc", "m2: not a finite number: abc"),
])
def test_host_refuses_unknown_or_unsettable_variables(host, fmu_dir, arg, message):
    """Value references come from modelDescription.xml; a wrong name is an error."""
    result = _run(host, [fmu_dir, 0.01, 10, 0.0, arg], _clean_env())
    assert result.returncode == EXIT_USAGE
    assert message in result.stderr
    assert result.stdout == ""
