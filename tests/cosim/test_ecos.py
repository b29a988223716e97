"""The FMUs in ecos, a native (C++) co-simulation engine, with no set-up.

ecos comes with the PyPI package ecospy (test extra): the command-line tool
``ecos`` and ``libecosc.so``, the C API of the same engine, which ecospy drives
in-process.  Both need ``libtbb.so.12`` from the PyPI package tbb.  The
command-line runs use a clean environment: ``env -i`` with only
``PATH=/usr/bin:/bin`` (where ``python3`` is another CPython installation than
the one that built the FMUs) and ``LD_LIBRARY_PATH`` = tbb's ``lib/`` folder:
no ``LD_PRELOAD``, no ``PYTHONHOME``.  ecos writes its CSV into the working
directory, so every run happens in ``tmp_path``.

Oracles: fmpy running the same plant FMU (plant alone); the project's system
master, ``python -m cosim run --system ... --coupling jacobi``, for the closed
loop.  ecos's fixed-step algorithm (``fixed_step_algorithm::step`` and
``simulation::step`` of ecos 0.7.2) sets each FMU's inputs, steps it and reads
its outputs, then transfers every connection and sets the transferred inputs:
the plant applies over [t_k, t_k + h) the torque the controller computed at
t_{k-1}, which is the master's ``jacobi`` coupling (README).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from contract import SMC_COLUMNS as COLUMNS
from furuta_model import PendulumParameters, PendulumState, parameter_names
from numpy.testing import assert_allclose

from cosim.plant import FmuPlant
from cosim.system import run_ssp
from cosim.variables import PLANT_OUTPUTS

ROOT = Path(__file__).resolve().parents[2]
SSP = ROOT / "build" / "FurutaClosedLoop.ssp"
STEP = 0.01
# ecos writes reals with std::to_string ("%f"): rounded to 6 decimals, so at most
# 0.5e-6 off the value it holds; 1e-12 covers the binary rounding of reading those
# decimals back and of the difference (values < 100) with a margin of 100x.
ECOS_CSV_ATOL = 0.5e-6 + 1e-12
# ecospy runs the same FMU code on the same interpreter with the same step sizes as
# the master: the states agree to the last bit (measured: 0); 1e-12 is the issue's
# bound for the same code, kept so that another libm cannot turn an ulp into a failure.
SAME_CODE_RTOL = 1e-12
# A run is an interpreter start-up plus at most 1000 steps of two FMUs: seconds.
TIMEOUT = 300
SEED = 20261215
STATES = tuple(PLANT_OUTPUTS)  # theta1 theta2 omega1 omega2
CONTROLLER_OUTPUTS = ("tau", "s", "d_hat", "kappa")


def _wheel_file(distribution: str, name: str, parent: str | None = None) -> Path:
    """The installed file ``name`` of ``distribution``, from its RECORD, or skip."""
    try:
        files = metadata.files(distribution) or []
    except metadata.PackageNotFoundError:
        pytest.skip(f"{distribution} is not installed (a test extra: make test installs it)")
    for entry in files:
        if entry.name == name and (parent is None or entry.parent.name == parent):
            return Path(entry.locate()).resolve()
    pytest.skip(f"{distribution} has no file {name} on this platform")


@pytest.fixture(scope="module")
def ecos() -> Path:
    """The ``ecos`` executable that ecospy's wheel installs into the venv's Scripts/."""
    if not sys.platform.startswith("linux"):
        pytest.skip("the FMUs' native no-set-up path is Linux's (binaries/linux64)")
    exe = _wheel_file("ecospy", "ecos", parent="Scripts")
    assert os.access(exe, os.X_OK), (
        f"{exe} has no run bit: make (tools/ecos_run_bits.py) sets it after pip install"
    )
    return exe


@pytest.fixture(scope="module")
def tbb_lib() -> Path:
    """The folder of ``libtbb.so.12`` (the tbb package's ``lib/``), which ecos needs."""
    return _wheel_file("tbb", "libtbb.so.12").parent


def _clean_env(tbb_lib: Path) -> dict:
    return {"PATH": "/usr/bin:/bin", "LD_LIBRARY_PATH": str(tbb_lib)}


def _run_ecos(ecos: Path, tbb_lib: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    p = subprocess.run(
        [str(ecos), "simulate", *args, "--logLevel", "warn"],
        cwd=cwd,
        env=_clean_env(tbb_lib),
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert p.returncode == 0, f"ecos exit status {p.returncode}\n{p.stdout}\n{p.stderr}"
    return p


def _run_ecospy(script: str, tbb_lib: Path, cwd: Path, *args: str) -> list:
    """Run ``script`` (ecospy, in-process) in a fresh interpreter; its JSON result.

    A fresh interpreter so that the FMUs run on a Python that has imported none of
    the working tree's modules (the FMUs then use that interpreter: a Python host);
    tbb's lib/ on LD_LIBRARY_PATH for libecosc.so.  ``script`` writes its result as
    JSON to the file named by its last argument.
    """
    _wheel_file("ecospy", "libecosc.so")
    out = cwd / "ecospy.json"
    p = subprocess.run(
        [sys.executable, "-c", script, *args, str(out)],
        cwd=cwd,
        env=_clean_env(tbb_lib),
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    return json.loads(out.read_text())


def _read_ecos_csv(path: Path) -> pd.DataFrame:
    """ecos's CSV with columns ``instance::name`` (the ``[REAL]`` tags dropped)."""
    frame = pd.read_csv(path, skipinitialspace=True)
    frame.columns = [c.split("[")[0] for c in frame.columns]
    return frame


# -- the plant FMU alone ------------------------------------------------------------

SCENARIO = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<ecos:Scenario xmlns:ecos="http://github.com/Ecos-platform/libecos/resources/schema/ScenarioConfig"\n'
    '               name="torque">\n'
    '  <ecos:action t="0.0"><ecos:variable id="instance::tau">'
    '<ecos:real value="0.01"/></ecos:variable></ecos:action>\n'
    '  <ecos:action t="0.5"><ecos:variable id="instance::tau">'
    '<ecos:real value="-0.02"/></ecos:variable></ecos:action>\n'
    "</ecos:Scenario>\n"
)


@pytest.mark.slow
@pytest.mark.parametrize("torque", [False, True], ids=["defaults", "torque-steps"])
def test_ecos_runs_the_plant_fmu_like_fmpy(ecos, tbb_lib, plant_fmu, tmp_path, torque):
    """``ecos simulate --path build/FurutaPendulum.fmu``: fmpy's states to ecos's 6 decimals.

    ecos's command line sets no start value of a lone FMU (test below); its scenario
    file sets variables during the run, here the input ``tau``: 0.01 N m from 0 s and
    -0.02 N m from 0.5 s, fed to fmpy as the same staircase.
    """
    from fmpy import simulate_fmu

    args = ["--path", str(plant_fmu), "--stopTime", "1", "--stepSize", str(STEP)]
    signal = None
    if torque:
        (tmp_path / "torque.xml").write_text(SCENARIO)
        args += ["--scenarioConfig", "torque.xml"]
        signal = np.array(
            [(0.0, 0.01), (0.5, 0.01), (0.5, -0.02), (1.0, -0.02)],
            dtype=[("time", np.float64), ("tau", np.float64)],
        )
    _run_ecos(ecos, tbb_lib, tmp_path, *args)
    got = _read_ecos_csv(tmp_path / "FurutaPendulum.csv")
    expected = simulate_fmu(
        str(plant_fmu),
        start_time=0.0,
        stop_time=1.0,
        output_interval=STEP,
        input=signal,
        output=list(STATES),
    )
    # ecos adds up its time (t + h) and steps while t + h <= stopTime: 99 steps to
    # 0.99 s here, the 100th would end at 1.0000000000000007 s.
    n = len(got)
    assert n == 100
    assert_allclose(got["time"], np.arange(n) * STEP, rtol=0, atol=1e-9)
    assert got["instance::theta2"].iloc[0] == 0.4  # the FMU's default start
    for name in STATES:
        assert_allclose(
            got[f"instance::{name}"], expected[name][:n], rtol=0, atol=ECOS_CSV_ATOL, err_msg=name
        )
    if torque:  # logged after each step: the torque just applied
        assert_allclose(got["instance::tau"][1:], np.where(np.arange(1, n) <= 50, 0.01, -0.02))


ECOSPY_PLANT_SCRIPT = """
import json, sys
from ecospy import EcosSimulation, EcosSimulationStructure

fmu, start, taus, out = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3]), sys.argv[4]
states = [f"plant::{v}" for v in ("theta1", "theta2", "omega1", "omega2")]
with EcosSimulationStructure() as structure:
    structure.add_model("plant", fmu)
    structure.add_parameter_set("start", {f"plant::{k}": v for k, v in start.items()})
    with EcosSimulation(structure=structure, step_size=0.01) as sim:
        sim.add_csv_writer("plant.csv")   # it marks every variable for reading
        if not sim.init(parameter_set="start"):
            sys.exit("ecos init failed")
        rows = [list(map(sim.get_real, states))]
        for tau in taus:
            sim.set_real("plant::tau", tau)   # applied before the next step
            sim.step()
            rows.append(list(map(sim.get_real, states)))
        sim.terminate()
with open(out, "w") as f:
    json.dump(rows, f)
"""


@pytest.mark.slow
def test_ecos_engine_sets_start_values_parameters_and_inputs(tbb_lib, plant_fmu, tmp_path):
    """Through ecospy, the engine sets a lone FMU's parameters and start values (a
    parameter set applied at initialization) and its input before every step; the
    states equal fmpy's (cosim.plant.FmuPlant, the same step sizes) to the last bit."""
    params = PendulumParameters().with_values(m2=0.3, c1=0.01)
    x0 = PendulumState(0.1, 0.3, -0.5, 1.0)
    taus = np.random.default_rng(SEED).uniform(-0.3, 0.3, size=200)
    start = {
        **{n: getattr(params, n) for n in parameter_names()},
        **{f"{n}_0": v for n, v in zip(PendulumState._fields, x0)},
    }
    got = np.array(
        _run_ecospy(
            ECOSPY_PLANT_SCRIPT,
            tbb_lib,
            tmp_path,
            str(plant_fmu),
            json.dumps(start),
            json.dumps(taus.tolist()),
        )
    )
    expected = []
    with FmuPlant(plant_fmu, log=lambda *msg: None) as plant:
        plant.initialize(params, x0)
        expected.append(plant.outputs())
        for k, tau in enumerate(taus):
            assert plant.do_step(k * STEP, STEP, float(tau))
            expected.append(plant.outputs())
    assert_allclose(got, np.array(expected), rtol=SAME_CODE_RTOL, atol=0)


# -- the closed loop ------------------------------------------------------------------


@pytest.fixture(scope="module")
def built_ssp():
    if not SSP.is_file():
        pytest.skip(f"{SSP} not built: run 'make fmu'")
    return SSP


@pytest.fixture(scope="module")
def ecos_closed_loop(ecos, tbb_lib, built_ssp, tmp_path_factory) -> pd.DataFrame:
    """The README's command: the demo scenario, 10 s at 0.01 s."""
    cwd = tmp_path_factory.mktemp("ecos-ssp")
    _run_ecos(
        ecos,
        tbb_lib,
        cwd,
        "--path",
        str(built_ssp),
        "--stopTime",
        "10",
        "--stepSize",
        str(STEP),
        "--parameterSet",
        "demo",
    )
    return _read_ecos_csv(cwd / "FurutaClosedLoop.csv")


@pytest.fixture(scope="module")
def master_jacobi(built_ssp, tmp_path_factory) -> pd.DataFrame:
    """``python -m cosim run --system build/FurutaClosedLoop.ssp --coupling jacobi``."""
    cwd = tmp_path_factory.mktemp("master")
    out = cwd / "jacobi.csv"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim",
            "run",
            "--system",
            str(built_ssp),
            "--coupling",
            "jacobi",
            "--out",
            str(out),
        ],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert p.returncode == 0, p.stderr
    frame = pd.read_csv(out)
    assert list(frame.columns) == list(COLUMNS)
    return frame


@pytest.mark.slow
def test_ecos_closed_loop_applies_the_demo_set_and_stabilises(ecos_closed_loop):
    e = ecos_closed_loop
    assert len(e) == 1001 and e["time"].iloc[-1] == 10.0  # 1000 steps, t = 0 .. 10 s
    # The demo set is applied: the plant starts from theta2 = 0.2 rad (its own default
    # is 0.4 rad, from which this controller loses the pendulum), smc-ann with lambda_u 3.
    assert e["plant::theta2"].iloc[0] == 0.2
    assert e["controller::variant"].iloc[0] == 2 and e["controller::lambda_u"].iloc[0] == 3.0
    # Stabilised: upright within 1 deg during the whole last second, the base back at
    # its set-point 0, after a transient in which the controller acted (|tau| up to
    # 0.35 N m).
    last_second = e["time"] >= 9.0
    assert np.all(np.abs(e.loc[last_second, "plant::theta2"]) < np.radians(1.0))
    assert abs(e["plant::theta1"].iloc[-1]) < 1e-3
    assert np.abs(e["plant::tau"]).max() > 0.1


@pytest.mark.slow
def test_ecos_applies_only_the_named_parameter_set(ecos, tbb_lib, built_ssp, tmp_path):
    """Without ``--parameterSet demo`` the SSD's values are not applied."""
    # 20 steps: ecos 0.7.2 dies of SIGFPE on runs of fewer than 10 steps (its
    # progress report divides by a tenth of the step count).
    _run_ecos(
        ecos,
        tbb_lib,
        tmp_path,
        "--path",
        str(built_ssp),
        "--stopTime",
        "0.2",
        "--stepSize",
        str(STEP),
    )
    e = _read_ecos_csv(tmp_path / "FurutaClosedLoop.csv")
    assert e["plant::theta2"].iloc[0] == 0.4  # the FMU's default start value


@pytest.mark.slow
def test_jacobi_master_reproduces_ecos(ecos_closed_loop, master_jacobi):
    """The master's ``jacobi`` coupling gives ecos's CSV to its 6 decimals."""
    e, m = ecos_closed_loop, master_jacobi
    assert len(e) == len(m)
    assert_allclose(e["time"], m["time"], rtol=0, atol=1e-9)
    for name in STATES:
        assert_allclose(e[f"plant::{name}"], m[name], rtol=0, atol=ECOS_CSV_ATOL, err_msg=name)
    # ecos logs the plant's tau after setting it: the torque applied over
    # [t_k, t_k + h), which is the master's logged tau.
    assert_allclose(e["plant::tau"], m["tau"], rtol=0, atol=ECOS_CSV_ATOL)
    # ecos reads the controller's outputs after setting x_k (its output of t_k); the
    # Jacobi master reads them at t_{k+1}, before the exchange (still those of t_k).
    for name in CONTROLLER_OUTPUTS:
        assert_allclose(
            e[f"controller::{name}"][:-1], m[name][1:], rtol=0, atol=ECOS_CSV_ATOL, err_msg=name
        )
    # and Gauss-Seidel (no delay) is another loop: the coupling is really found
    gs = run_ssp(SSP).frame
    assert np.max(np.abs(gs["theta2"] - e["plant::theta2"])) > 1e-2


ECOSPY_SSP_SCRIPT = """
import json, sys
from ecospy import EcosSimulation

ssp, n, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
names = [f"plant::{v}" for v in ("theta1", "theta2", "omega1", "omega2", "tau")]
names += [f"controller::{v}" for v in ("tau", "s", "d_hat", "kappa")]
with EcosSimulation(ssp_path=ssp, step_size=0.01) as sim:
    sim.add_csv_writer("system.csv")   # it marks every variable for reading
    if not sim.init(parameter_set="demo"):
        sys.exit("ecos init failed")
    rows = [[sim.get_time(), *map(sim.get_real, names)]]
    for _ in range(n):
        sim.step()
        rows.append([sim.get_time(), *map(sim.get_real, names)])
    sim.terminate()
with open(out, "w") as f:
    json.dump(rows, f)
"""


@pytest.mark.slow
def test_ecospy_in_process_equals_the_jacobi_master_bit_for_bit(
    tbb_lib, built_ssp, master_jacobi, tmp_path
):
    """ecospy drives the same engine (libecosc.so, ecos 0.7.2) and returns full doubles."""
    e = np.array(_run_ecospy(ECOSPY_SSP_SCRIPT, tbb_lib, tmp_path, str(built_ssp), "1000"))
    m = master_jacobi
    # ecos adds up its time: 1000 additions, each rounded by at most half an ulp of
    # 10 s (8.9e-16), stay within 1e-12 of k h (measured 1.7e-13)
    assert_allclose(e[:, 0], m["time"], rtol=0, atol=1e-12)
    assert_allclose(e[:, 1:5], m[list(STATES)], rtol=SAME_CODE_RTOL, atol=0)
    assert_allclose(e[:, 5], m["tau"], rtol=SAME_CODE_RTOL, atol=0)
    assert_allclose(e[:-1, 6:10], m[list(CONTROLLER_OUTPUTS)][1:], rtol=SAME_CODE_RTOL, atol=0)
