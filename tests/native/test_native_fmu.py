"""The native editions (``build/native/``) against the pythonfmu editions they are generated from.

Oracles:

* the pythonfmu editions (``build/FurutaPendulum.fmu``, FMI 2.0, and
  ``build/fmi3/FurutaPendulum.fmu``, FMI 3.0), which run ``furuta_model``'s
  Python: the native C is translated from it with its order of operations, so
  on x86_64-linux the outputs must be the same bits, and every refusal the
  same message at the same status;
* ``furuta_model.advance`` in this process (the source itself);
* for Model Exchange, DOP853 at 1e-12 on the sympy-derived equations
  (``tests/framework/test_fmi3.py``'s reference and tolerance);
* the master's CSV of the default FMU, byte for byte;
* a build from a copy of the source tree with one coefficient changed: both
  editions must change, and alike.

All runs here use the linux binaries; the other platforms are
``tests/native/test_host_platforms.py``'s (wine, qemu) and
``tests/native/test_native_interop.py``'s (exports, source-code build, other tools).
"""

from __future__ import annotations

import ctypes
import math
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from furuta_model import PendulumParameters, advance
from numpy.testing import assert_allclose, assert_array_equal

from cosim.fmu import Fmu3Instance, FmuInstance, fmi_version

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build"
NATIVE = {
    2: BUILD / "native" / "FurutaPendulum.fmu",
    3: BUILD / "native" / "fmi3" / "FurutaPendulum.fmu",
}
PYTHONFMU = {2: BUILD / "FurutaPendulum.fmu", 3: BUILD / "fmi3" / "FurutaPendulum.fmu"}
OUTPUTS = ("theta1", "theta2", "omega1", "omega2")
SEED = 18_2026
#: Random Co-Simulation cases, steps per case, and the step sizes drawn from [s]
#: (0.035 s is 7.000000000000001 substeps of 5 ms in binary floating point).
N_CASES, N_STEPS = 25, 60
STEP_SIZES = (0.001, 0.005, 0.01, 0.0123, 0.035, 0.1)
CONTROLLERS = ("smc-sgn", "smc-sat", "smc-ann", "lqr")


def _need(*paths: Path) -> None:
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        pytest.skip(f"{', '.join(missing)} not built: run 'make fmu' (make test does it)")


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def version(request) -> int:
    _need(NATIVE[request.param], PYTHONFMU[request.param])
    return request.param


def _quiet(*_args) -> None:
    pass


def _instance(fmu: Path, log=_quiet, interface: str = "co-simulation"):
    cls = Fmu3Instance if fmi_version(fmu).startswith("3") else FmuInstance
    return cls(fmu, "p", log=log, interface=interface)


# -- Co-Simulation: the same bits -------------------------------------------------


def _random_case(rng: random.Random):
    base = PendulumParameters()
    p = {
        n: getattr(base, n) * rng.uniform(0.5, 1.5)
        for n in ("m2", "l1", "l2", "I1", "I2", "c1", "c2", "g")
    }
    # half the cases with a binding torque limit and Coulomb friction (their branches)
    if rng.random() < 0.5:
        p.update(
            tau_max=rng.uniform(0.05, 0.4),
            fc1=rng.uniform(0.0, 0.01),
            fc2=rng.uniform(0.0, 0.001),
            omega_c=rng.uniform(0.005, 0.05),
        )
    x0 = {
        "theta1_0": rng.uniform(-3, 3),
        "theta2_0": rng.uniform(-3, 3),
        "omega1_0": rng.uniform(-5, 5),
        "omega2_0": rng.uniform(-5, 5),
    }
    taus = [rng.uniform(-0.5, 0.5) for _ in range(N_STEPS)]
    return p, x0, rng.choice(STEP_SIZES), taus


def _run_cs(fmu: Path, start: dict, h: float, taus) -> np.ndarray:
    with _instance(fmu) as inst:
        inst.initialize(start)
        out, tau = inst.port(OUTPUTS), inst.port(("tau",))
        rows = [out.get()]
        for k, value in enumerate(taus):
            tau.set((value,))
            assert inst.do_step(k * h, h)
            rows.append(out.get())
    return np.array(rows)


def test_native_co_simulation_is_bit_identical_to_pythonfmu(version):
    rng = random.Random(SEED + version)
    for case in range(N_CASES):
        p, x0, h, taus = _random_case(rng)
        start = {**p, **x0}
        native = _run_cs(NATIVE[version], start, h, taus)
        assert_array_equal(
            native, _run_cs(PYTHONFMU[version], start, h, taus), err_msg=f"case {case}, h = {h}"
        )
        x, params = tuple(x0.values()), PendulumParameters(**p)
        expected = [x]
        for tau in taus:
            x = advance(x, tau, params, h)
            expected.append(x)
        assert_array_equal(native, np.array(expected), err_msg=f"case {case}")


# -- refusals: the same messages at the same statuses ------------------------------------


class _Raw:
    """FMI calls by name on one instance, with the status each returns (no exceptions)."""

    def __init__(self, fmu: Path):
        self.messages = []
        self.inst = _instance(
            fmu, log=lambda _i, status, _c, message: self.messages.append((status, message))
        )
        self.three = fmi_version(fmu).startswith("3")
        self.dll, self.c = self.inst.dll, self.inst.component

    def __call__(self, op, *args):
        dll, c = self.dll, self.c
        if op == "enter":
            if self.three:
                return dll.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0)
            dll.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
            return dll.fmi2EnterInitializationMode(c)
        if op == "exit":
            return (
                dll.fmi3ExitInitializationMode if self.three else dll.fmi2ExitInitializationMode
            )(c)
        if op == "terminate":
            return (dll.fmi3Terminate if self.three else dll.fmi2Terminate)(c)
        if op == "step":
            t, h = args
            if self.three:
                flags = [ctypes.c_bool() for _ in range(3)]
                last = ctypes.c_double()
                return dll.fmi3DoStep(c, t, h, True, *map(ctypes.byref, flags), ctypes.byref(last))
            return dll.fmi2DoStep(c, t, h, 1)
        name_or_vr = args[0]
        vr = self.inst.vr[name_or_vr] if isinstance(name_or_vr, str) else name_or_vr
        vrs = (ctypes.c_uint * 1)(vr)
        value = (ctypes.c_double * 1)(args[1] if op == "set" else 0.0)
        if op == "set":
            return (
                dll.fmi3SetFloat64(c, vrs, 1, value, 1)
                if self.three
                else dll.fmi2SetReal(c, vrs, 1, value)
            )
        status = (
            dll.fmi3GetFloat64(c, vrs, 1, value, 1)
            if self.three
            else dll.fmi2GetReal(c, vrs, 1, value)
        )
        return status, repr(value[0])


INF, NAN = math.inf, math.nan
ENTER, EXIT = ("enter",), ("exit",)
REFUSAL_CASES = {
    "mass not positive": [ENTER, ("set", "m2", -1.0), EXIT, ("step", 0.0, 0.01)],
    "inertia zero": [ENTER, ("set", "I1", 0.0), EXIT, ("step", 0.0, 0.01)],
    "damping negative": [ENTER, ("set", "c1", -1.0), EXIT],
    "gravity infinite": [ENTER, ("set", "g", INF), EXIT],
    "initial angle nan": [ENTER, ("set", "theta2_0", NAN), EXIT, ("step", 0.0, 0.01)],
    "step before initialization": [("step", 0.0, 0.01)],
    "step sizes": [
        ENTER,
        EXIT,
        ("step", 0.0, 0.0),
        ("step", 0.0, -1.0),
        ("step", 0.0, INF),
        ("step", 0.0, NAN),
        ("step", 0.0, 1e300),
        ("step", 0.0, 5000.000001),
        ("step", 0.0, 0.01),
        ("get", "theta2"),
    ],
    # after a first step: pythonfmu3 takes its time from the first doStep (its
    # startTime is not passed on), the native FMU from enterInitializationMode
    "communication point": [
        ENTER,
        EXIT,
        ("step", 0.0, 0.01),
        ("step", 0.5, 0.01),
        ("step", 0.0, 0.01),
        ("step", 0.01, 0.01),
    ],
    "torque not finite": [
        ENTER,
        EXIT,
        ("set", "tau", NAN),
        ("step", 0.0, 0.01),
        ("set", "tau", -INF),
        ("step", 0.0, 0.01),
    ],
    "unknown value reference": [
        ("get", 999_999),
        ("set", 999_999, 1.0),
        ENTER,
        EXIT,
        ("get", 999_999),
    ],
    "exit twice": [ENTER, EXIT, EXIT, ("step", 0.0, 0.01)],
    "terminated": [
        ENTER,
        EXIT,
        ("step", 0.0, 0.01),
        ("terminate",),
        ("step", 0.01, 0.01),
        ("get", "omega1"),
    ],
    "state becomes non-finite": [
        ENTER,
        ("set", "omega2_0", 1e200),
        EXIT,
        ("step", 0.0, 0.01),
        ("get", "omega2"),
    ],
    "initial value sets the output": [
        ENTER,
        ("set", "theta2_0", 0.7),
        ("get", "theta2"),
        EXIT,
        ("get", "theta2"),
    ],
    # tau_applied is computed with the parameters set so far: NaN while they are invalid
    "computed output": [
        ("get", "tau_applied"),
        ENTER,
        ("set", "tau_max", 0.3),
        ("set", "tau", 0.5),
        ("get", "tau_applied"),
        ("set", "m2", -1.0),
        ("get", "tau_applied"),
        EXIT,
        ("get", "tau_applied"),
        ("set", "tau", -2.0),
        ("get", "tau_applied"),
    ],
    "torque limit not positive": [ENTER, ("set", "tau_max", 0.0), EXIT, ("step", 0.0, 0.01)],
    "friction scale nan": [ENTER, ("set", "omega_c", NAN), EXIT],
}


def _transcript(fmu: Path, ops) -> list:
    raw = _Raw(fmu)
    try:
        lines = []
        for op in ops:
            before = len(raw.messages)
            result = raw(*op)
            lines.append((op, result, raw.messages[before:]))
        return lines
    finally:
        raw.inst.close()


@pytest.mark.parametrize("case", list(REFUSAL_CASES))
def test_native_refuses_as_the_pythonfmu_edition_does(version, case):
    ops = REFUSAL_CASES[case]
    native = _transcript(NATIVE[version], ops)
    assert native == _transcript(PYTHONFMU[version], ops)
    logged = {status for _, _, messages in native for status, _ in messages}
    if case not in ("initial value sets the output",):
        assert logged & {"error", "discard"}, f"{case}: nothing was refused: {native}"


@pytest.mark.parametrize("name", ["m2", "theta1"])
def test_native_refuses_what_fmi_forbids_after_initialization(version, name):
    """Where the pythonfmu FMI 2.0 edition accepts a forbidden set (pythonfmu does not
    stop it), the native one refuses it, in both versions, and changes nothing."""
    ops = [ENTER, EXIT, ("get", name), ("set", name, 7.0), ("get", name)]
    (_, _, _), (_, before, _), (_, status, messages), (_, after, _) = _transcript(
        NATIVE[version], ops
    )[1:]
    assert status == 3 and after == before and messages[0][0] == "error"
    assert f"{name} " in messages[0][1] and "refused" in messages[0][1]


# -- FMU state ----------------------------------------------------------------------


def _continue(slave, put, get, vr, t0: float, h: float, taus) -> list:
    rows = []
    for k, tau in enumerate(taus):
        put([vr["tau"]], [tau])
        slave.doStep(t0 + k * h, h)
        rows.append(get([vr[n] for n in OUTPUTS]))
    return rows


def test_native_fmu_state_get_set_serialize_and_restore(version):
    from fmpy.fmi1 import FMICallException

    rng = random.Random(SEED)
    taus = [rng.uniform(-0.3, 0.3) for _ in range(40)]
    h = 0.01
    with _instance(NATIVE[version]) as inst, _instance(NATIVE[version]) as other:
        inst.initialize({"theta2_0": 0.3})
        other.initialize({})
        s, vr = inst.slave, inst.vr
        put, get = (s.setFloat64, s.getFloat64) if version == 3 else (s.setReal, s.getReal)
        _continue(s, put, get, vr, 0.0, h, taus[:10])
        state = s.getFMUState()
        blob = s.serializeFMUState(state)
        first = _continue(s, put, get, vr, 0.1, h, taus[10:])
        s.setFMUState(state)
        assert _continue(s, put, get, vr, 0.1, h, taus[10:]) == first
        s.freeFMUState(state)
        # a serialized state into another instance: the same continuation
        o = other.slave
        restored = o.deserializeFMUState(blob)
        o.setFMUState(restored)
        o.freeFMUState(restored)
        oput, oget = (o.setFloat64, o.getFloat64) if version == 3 else (o.setReal, o.getReal)
        assert _continue(o, oput, oget, vr, 0.1, h, taus[10:]) == first
        # a damaged buffer is refused, and the instance goes on
        for bad in (blob[:-1], b"\0" * len(blob), blob[:8]):
            with pytest.raises(FMICallException):
                o.deserializeFMUState(bad)
        assert len(_continue(o, oput, oget, vr, 0.4, h, taus[:3])) == 3  # from t = 0.1 + 30 h


# -- the master: the same CSV bytes ---------------------------------------------------------


def _cosim(*args, cwd=ROOT):
    p = subprocess.run(
        [sys.executable, "-m", "cosim", "run", *args],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
    )
    assert p.returncode == 0, p.stderr[-3000:]


@pytest.mark.slow
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_cosim_run_with_a_native_plant_writes_the_default_runs_bytes(controller, tmp_path):
    _need(*NATIVE.values(), PYTHONFMU[2])
    _cosim("--controller", controller, "--out", str(tmp_path / "default.csv"))
    for v, fmu in NATIVE.items():
        _cosim(
            "--controller", controller, "--fmu", str(fmu), "--out", str(tmp_path / f"native{v}.csv")
        )
        assert (tmp_path / f"native{v}.csv").read_bytes() == (
            tmp_path / "default.csv"
        ).read_bytes(), (controller, v)


@pytest.mark.slow
@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_a_system_with_the_native_plant_runs_as_with_the_pythonfmu_plant(coupling, tmp_path):
    """The SSP closed loop (plant and controller FMUs) with the native FMI 2.0 plant in it."""
    from cosim.config import make_scenario
    from cosim.system import build_system_files

    _need(NATIVE[2], BUILD / "FurutaClosedLoop.ssp", BUILD / "SmcAnnController.fmu")
    fmus = tmp_path / "fmus"
    fmus.mkdir()
    shutil.copy(NATIVE[2], fmus / "FurutaPendulum.fmu")
    shutil.copy(BUILD / "SmcAnnController.fmu", fmus / "SmcAnnController.fmu")
    ssp, _ = build_system_files(make_scenario("demo"), fmus, tmp_path, parameter_set="demo")
    for system, out in ((BUILD / "FurutaClosedLoop.ssp", "python.csv"), (ssp, "native.csv")):
        _cosim("--system", str(system), "--coupling", coupling, "--out", str(tmp_path / out))
    assert (tmp_path / "native.csv").read_bytes() == (tmp_path / "python.csv").read_bytes()


# -- Model Exchange ------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("case", range(3))
def test_native_model_exchange_matches_an_independent_solution(version, case):
    from fmpy import simulate_fmu
    from test_fmi3 import ME_CASES, ME_RANGE_TOL, ME_RTOL, _reference, _start_values

    p, x0, tau = ME_CASES[case]
    t_end, dt = 2.0, 0.01
    result = simulate_fmu(
        str(NATIVE[version]),
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=ME_RTOL,
        stop_time=t_end,
        output_interval=dt,
        start_values={**_start_values(p, x0), "tau": tau},
        output=OUTPUTS,
    )
    rows = np.array([list(map(float, r)) for r in result.tolist()])
    ref = _reference(p, x0, tau, rows[:, 0])
    for j, name in enumerate(OUTPUTS):
        span = np.ptp(ref[:, j])
        assert_allclose(rows[:, 1 + j], ref[:, j], rtol=0, atol=ME_RANGE_TOL * span, err_msg=name)


@pytest.mark.slow
def test_cosim_model_exchange_runs_take_the_native_fmus(tmp_path):
    """The derivatives are the same bits, so CVode's run is too: the same CSV as pythonfmu3's."""
    _need(*NATIVE.values(), PYTHONFMU[3])
    args = ("--t-end", "3", "--interface", "model-exchange")
    _cosim(*args, "--fmu", str(PYTHONFMU[3]), "--out", str(tmp_path / "python.csv"))
    for v, fmu in NATIVE.items():
        _cosim(*args, "--fmu", str(fmu), "--out", str(tmp_path / f"native{v}.csv"))
        assert (tmp_path / f"native{v}.csv").read_bytes() == (
            tmp_path / "python.csv"
        ).read_bytes(), v


# -- one source: change a coefficient, every edition follows ------------------------------------

#: The changed coefficient: the Coriolis term's 2.0 of Eq. (2), in dynamics.py.
ORIGINAL, CHANGED = (
    "-2.0 * m2l2 * p.l2 * s2 * c2 * w1 * w2",
    "-2.5 * m2l2 * p.l2 * s2 * c2 * w1 * w2",
)


@pytest.mark.slow
def test_a_changed_coefficient_changes_every_edition_alike(tmp_path):
    _need(NATIVE[2], PYTHONFMU[2])
    tree = tmp_path / "tree"
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
    for folder in ("fmu_src", "controllers"):
        shutil.copytree(ROOT / folder, tree / folder, ignore=ignore)
    dynamics = tree / "fmu_src" / "embedded" / "furuta_model" / "dynamics.py"
    text = dynamics.read_text()
    assert text.count(ORIGINAL) == 1
    dynamics.write_text(text.replace(ORIGINAL, CHANGED))
    env = {**os.environ, "SOURCE_DATE_EPOCH": "0"}
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "fmu_src.packaging.build",
            "--root",
            str(tree),
            "--dest",
            str(tmp_path / "build"),
            "--only",
            "FurutaPendulum.fmu",
            "--only",
            "native/FurutaPendulum.fmu",
        ],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=ROOT,
        env=env,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    changed_py = tmp_path / "build" / "FurutaPendulum.fmu"
    changed_native = tmp_path / "build" / "native" / "FurutaPendulum.fmu"
    start = {"theta2_0": 0.5, "omega1_0": 2.0, "omega2_0": -1.0}
    taus = [0.05] * 50
    runs = {
        fmu: _run_cs(fmu, start, 0.01, taus)
        for fmu in (PYTHONFMU[2], NATIVE[2], changed_py, changed_native)
    }
    assert_array_equal(runs[changed_native], runs[changed_py])
    assert_array_equal(runs[NATIVE[2]], runs[PYTHONFMU[2]])
    assert not np.array_equal(runs[changed_native], runs[NATIVE[2]])
