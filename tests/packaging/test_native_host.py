"""The plant FMU in a native, non-Python host: tools/fmi_host/fmi2_host.c.

The C importer is compiled with gcc and loads the FMU's binary the way C tools
(OMSimulator, fmuCheck, Dymola) do, in a clean environment: no LD_PRELOAD, no
PYTHONHOME, no PYTHONPATH, PATH=/usr/bin:/bin (whose python3 is, on the
development machines, another CPython installation than the one that builds the
FMU).  The FMU's native loader finds the CPython by itself.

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
from furuta_model import PendulumParameters, PendulumState, parameter_names
from numpy.testing import assert_allclose

from cosim.plant import FmuPlant
from cosim.variables import PLANT_OUTPUTS

ROOT = Path(__file__).resolve().parents[2]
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
        [
            gcc,
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-O2",
            "-I",
            str(headers),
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
        pytest.skip(
            f"{sys.executable} has no shared libpython (static build: "
            "Py_ENABLE_SHARED = 0), so a C host cannot load a pythonfmu binary"
        )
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
    return subprocess.run(
        [str(host), *map(str, args)], capture_output=True, text=True, env=env, timeout=TIMEOUT
    )


def _scenario():
    """Non-default parameters and state, random torques: nothing the defaults hide."""
    params = PendulumParameters().with_values(m2=0.3, c1=0.01)
    x0 = PendulumState(0.1, 0.3, -0.5, 1.0)
    taus = np.random.default_rng(SEED).uniform(-0.3, 0.3, size=200)
    return params, x0, 0.01, taus


def _start_values(params: PendulumParameters, x0: PendulumState) -> list[str]:
    values = {
        **{n: getattr(params, n) for n in parameter_names()},
        **{f"{n}_0": v for n, v in zip(PendulumState._fields, x0)},
    }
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
    for sign in ("Fatal Python error", "Segmentation fault", "Traceback", "] error ", "] fatal "):
        assert sign not in result.stderr, result.stderr


def test_native_host_equals_fmpy(host, fmu_dir, plant_fmu, tmp_path):
    """No set-up at all: no LD_PRELOAD, no PYTHONHOME, PATH=/usr/bin:/bin, whose
    python3 is another CPython installation than the one that built the FMU."""
    params, x0, step, taus = _scenario()
    tau_file = tmp_path / "tau.txt"
    tau_file.write_text("".join(f"{float(t)!r}\n" for t in taus))
    result = _run(
        host, [fmu_dir, step, len(taus), tau_file, *_start_values(params, x0)], _clean_env()
    )
    _assert_clean_exit(result)
    header, rows = _host_csv(result.stdout)
    assert header == ["time", *PLANT_OUTPUTS]
    assert rows.shape == (len(taus) + 1, 1 + len(PLANT_OUTPUTS))
    # t_k = k h, printed round-trip exact.
    assert_allclose(rows[:, 0], np.arange(len(taus) + 1) * step, rtol=0, atol=0)
    expected = _fmpy_outputs(plant_fmu, params, x0, step, taus)
    assert_allclose(rows[:, 1:], expected, rtol=SAME_CODE_RTOL, atol=0)


def test_the_readme_recipe_of_before_still_works(host, fmu_dir, libpython, plant_fmu, tmp_path):
    """LD_PRELOAD and PYTHONHOME set by hand: the loader uses the preloaded CPython."""
    params, x0, step, taus = _scenario()
    tau_file = tmp_path / "tau.txt"
    tau_file.write_text("".join(f"{float(t)!r}\n" for t in taus))
    result = _run(
        host,
        [fmu_dir, step, len(taus), tau_file, *_start_values(params, x0)],
        _preload_env(libpython),
    )
    _assert_clean_exit(result)
    expected = _fmpy_outputs(plant_fmu, params, x0, step, taus)
    assert_allclose(_host_csv(result.stdout)[1][:, 1:], expected, rtol=SAME_CODE_RTOL, atol=0)


def test_native_host_reset_replays_the_first_run(host, fmu_dir):
    """fmi2Reset and a new initialization give the first run again, bit for bit."""
    params, x0, step, _ = _scenario()
    result = _run(
        host, ["--reset-check", fmu_dir, step, 100, 0.05, *_start_values(params, x0)], _clean_env()
    )
    _assert_clean_exit(result)
    assert len(result.stdout.splitlines()) == 1 + 101


def test_native_host_reports_a_refused_initialization(host, fmu_dir):
    """The FMU's refusal reaches the C logger with its status, and the refusing call
    returns fmi2Error (pythonfmu alone returns fmi2OK there; the loader makes it honest)."""
    result = _run(host, [fmu_dir, 0.01, 10, 0.0, "m2=-1"], _clean_env())
    assert result.returncode == EXIT_FMI, result.stderr
    assert "[plant] error" in result.stderr
    assert "parameter m2 (pendulum mass) must be > 0" in result.stderr
    assert "fmi2ExitInitializationMode returned error" in result.stderr


def _loaded_libpythons(stderr: str) -> list[str]:
    """libpython files the dynamic loader initialised (LD_DEBUG=libs lines)."""
    return sorted(
        {
            line.split("calling init: ")[1].strip()
            for line in stderr.splitlines()
            if "calling init: " in line and "libpython3" in line
        }
    )


def test_the_build_interpreter_comes_before_the_sonames(host, fmu_dir, libpython):
    """In a clean environment the loader takes the libpython recorded at build time,
    although the soname libpython3.X.so.1.0 would find another installation first."""
    result = _run(host, [fmu_dir, 0.01, 5, 0.0], _clean_env(LD_DEBUG="libs"))
    _assert_clean_exit(result)
    assert _loaded_libpythons(result.stderr) == [str(libpython)]


def test_a_decoy_python_on_path_and_a_wrong_pythonhome_change_nothing(host, fmu_dir, tmp_path):
    """The interpreter's home is that of the libpython loaded.  A decoy installation of
    the same version first on PATH (which broke pythonfmu's start-up with "Fatal Python
    error" before) and PYTHONHOME pointing at it do not matter."""
    decoy = tmp_path / "decoy"
    (decoy / "bin").mkdir(parents=True)
    (decoy / "bin" / "python3").write_text("#!/bin/sh\n")
    (decoy / "bin" / "python3").chmod(0o755)
    stdlib = decoy / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    (stdlib / "lib-dynload").mkdir(parents=True)
    (stdlib / "os.py").write_text("")  # the landmark CPython looks for
    path = f"{decoy / 'bin'}:/usr/bin:/bin"
    args = [fmu_dir, 0.01, 10, 0.0]
    reference = _run(host, args, _clean_env())
    _assert_clean_exit(reference)
    for env in (_clean_env(PATH=path), _clean_env(PATH=path, PYTHONHOME=str(decoy))):
        result = _run(host, args, env)
        _assert_clean_exit(result)
        assert result.stdout == reference.stdout


def _other_pythons() -> list[Path]:
    """Shared libpythons 3.10+ of other installations on this machine (pyenv's)."""
    found = []
    for minor in (10, 11, 12, 13):
        for lib in Path.home().glob(f".pyenv/versions/3.{minor}.*/lib/libpython3.{minor}.so.1.0"):
            if lib.resolve() != _shared_libpython().resolve():
                found.append(lib)
    return found


def test_furuta_fmu_libpython_selects_the_interpreter(host, fmu_dir):
    """$FURUTA_FMU_LIBPYTHON names the libpython to load: another minor version gives
    the same bits (stable ABI), and it is that library that the loader initialised."""
    others = _other_pythons()
    if not others:
        pytest.skip("no other shared CPython 3.10+ installed to select")
    args = [fmu_dir, 0.01, 50, 0.02, "theta2_0=0.3"]
    reference = _run(host, args, _clean_env())
    _assert_clean_exit(reference)
    for lib in others:
        result = _run(host, args, _clean_env(FURUTA_FMU_LIBPYTHON=str(lib), LD_DEBUG="libs"))
        _assert_clean_exit(result)
        assert _loaded_libpythons(result.stderr) == [str(lib)]
        assert result.stdout == reference.stdout


@pytest.mark.parametrize(
    "target, reason",
    [
        ("/nonexistent/libpython3.11.so.1.0", "cannot open shared object file"),
        ("/etc/passwd", "invalid ELF header"),
        ("libc.so.6", "not a CPython library (no Py_GetVersion)"),
    ],
)
def test_a_bad_furuta_fmu_libpython_is_refused_with_a_message(host, fmu_dir, target, reason):
    """An explicit choice that is not a CPython 3.10+: fmi2Instantiate returns NULL after
    an error message naming the variable and the reason; no fallback, no crash."""
    result = _run(host, [fmu_dir, 0.01, 10, 0.0], _clean_env(FURUTA_FMU_LIBPYTHON=target))
    assert result.returncode == EXIT_FMI, result.stderr
    assert "[plant] error logStatusError: no usable Python for this FMU" in result.stderr
    assert f"$FURUTA_FMU_LIBPYTHON = {target}: " in result.stderr
    assert reason in result.stderr
    assert "set FURUTA_FMU_LIBPYTHON to the path of its libpython3.X.so.1.0" in result.stderr
    assert "fmi2Instantiate returned NULL" in result.stderr
    assert result.stdout == ""


def test_a_too_old_python_is_refused(host, fmu_dir):
    old = sorted(Path.home().glob(".pyenv/versions/3.9.*/lib/libpython3.9.so.1.0"))
    if not old:
        pytest.skip("no CPython 3.9 shared library installed to try")
    result = _run(host, [fmu_dir, 0.01, 10, 0.0], _clean_env(FURUTA_FMU_LIBPYTHON=str(old[0])))
    assert result.returncode == EXIT_FMI, result.stderr
    assert "is too old (3.10 or newer needed)" in result.stderr


def _all_libpythons() -> list[str]:
    """Every libpython3.1x.so.1.0 the dynamic loader could find (ld.so.cache), plus the
    one recorded at build time."""
    listing = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True).stdout
    paths = {
        line.split("=>")[1].strip()
        for line in listing.splitlines()
        if "=>" in line and "libpython3.1" in line and ".so.1.0" in line
    }
    return sorted({str(Path(p).resolve()) for p in paths} | {str(_shared_libpython().resolve())})


def test_no_python_anywhere_is_an_error_naming_every_place_looked_at(host, fmu_dir, libpython):
    """With every libpython on the machine hidden (a private mount namespace binds
    /dev/null over each), fmi2Instantiate returns NULL after one message that lists the
    process, $FURUTA_FMU_LIBPYTHON, the build's libpython and every soname tried."""
    unshare = shutil.which("unshare")
    if unshare is None or subprocess.run([unshare, "-m", "true"]).returncode != 0:
        pytest.skip("unshare -m is not available: cannot hide the installed libpythons")
    hide = "; ".join(f"mount --bind /dev/null {p}" for p in _all_libpythons())
    script = f"{hide}; exec {host} {fmu_dir} 0.01 10 0.0"
    result = subprocess.run(
        [unshare, "-m", "sh", "-c", script],
        capture_output=True,
        text=True,
        env=_clean_env(),
        timeout=TIMEOUT,
    )
    assert result.returncode == EXIT_FMI, result.stderr
    for place in (
        "in the process: no CPython",
        "$FURUTA_FMU_LIBPYTHON: not set",
        f"the build's libpython {libpython}: ",
        *(f"soname libpython3.{m}.so.1.0: " for m in (13, 12, 11, 10)),
    ):
        assert place in result.stderr, result.stderr
    assert "fmi2Instantiate returned NULL" in result.stderr
    assert result.stdout == ""


def test_the_exit_releases_pythonfmus_state_once(host, fmu_dir):
    """pythonfmu resets its interpreter state from an ELF destructor after the state's
    own static destructor: a double free at exit (valgrind: an invalid read in
    finalizePythonInterpreter; glibc: "free(): corrupted unsorted chunks" when the memory
    was reused).  The loader runs finalizePythonInterpreter from an exit handler first;
    valgrind's memcheck then finds no error at all in a whole run, exit included."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind not found: the exit path cannot be checked for invalid reads")
    result = subprocess.run(
        [
            valgrind,
            "--error-exitcode=99",
            "--errors-for-leak-kinds=none",
            str(host),
            str(fmu_dir),
            "0.01",
            "20",
            "0.0",
        ],
        capture_output=True,
        text=True,
        env=_clean_env(),
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in result.stderr, result.stderr[-3000:]


@pytest.mark.parametrize(
    "arg, message",
    [
        ("m3=1", "the FMU has no variable m3"),
        ("theta1=1", "variable theta1 has causality output and type Real"),
        ("m2=abc", "m2: not a number or +-inf: abc"),
        ("m2=nan", "m2: not a number or +-inf: nan"),
    ],
)
def test_host_refuses_unknown_or_unsettable_variables(host, fmu_dir, arg, message):
    """Value references come from modelDescription.xml; a wrong name is an error."""
    result = _run(host, [fmu_dir, 0.01, 10, 0.0, arg], _clean_env())
    assert result.returncode == EXIT_USAGE
    assert message in result.stderr
    assert result.stdout == ""
