"""The FMI 2.0 plant FMU (pythonfmu, ``furuta_fmi.fmi2``) under fmpy: interface, values, refusals.

Oracles: fmpy's own modelDescription validator; the in-process model package
(furuta_model.advance), which the FMU must reproduce bit for bit since it runs
the same code; and the slave class run without FMI (the python backend).

The boundary, as a property test: for random parameters, initial states,
torques, step sizes and call orders, valid and invalid,

* the host process never crashes (it runs this test);
* every refusal is a :class:`cosim.fmu.FmuError` whose text, logged by
  the FMU at status ``error``, names the problem;
* every accepted step equals the in-process model (furuta_model.advance),
  the oracle, to the last bit;
* a step whose state would become non-finite is discarded with the state kept.

Typed access of both FMI 2.0 FMUs (the plant and the controller):
fmi2Get*/fmi2Set* with a wrong value reference is a refusal, never a crash.
pythonfmu's Fmi2Slave raises for a value reference it does not know or of
another type; pythonfmu 0.7 answers with fmi2Fatal and releases the slave's
objects twice, which corrupts the host.  The slaves refuse instead (status
error in the log, nothing changed; ``furuta_fmi.fmi2.RefusingAccess``).
Run on the built FMUs in a fresh process, many times over, then a normal run
in the same process must still give the model's numbers.
"""

from __future__ import annotations

import ctypes
import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from furuta_model import (
    ParameterError,
    PendulumParameters,
    PendulumState,
    advance,
    parameter_info,
    parameter_names,
)
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from cosim.api import simulate
from cosim.config import make_scenario
from cosim.fmu import FmuError
from cosim.plant import FmuPlant, PythonPlant

# The FMU runs the very same Python code as the in-process model in the same
# interpreter, so results agree to the last bit; 1e-12 is the bound.
SAME_CODE_RTOL = 1e-12
SEED = 20261213


def _collecting_log():
    messages = []
    return messages, (lambda inst, status, cat, msg: messages.append((status, msg)))


def test_fmpy_validate_reports_no_problems(plant_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(plant_fmu)) == []


def test_model_description_interface(plant_fmu):
    with zipfile.ZipFile(plant_fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    assert root.get("fmiVersion") == "2.0"
    assert root.find("CoSimulation").get("modelIdentifier") == "FurutaPendulum"
    variables = {v.get("name"): v for v in root.iter("ScalarVariable")}
    defaults = PendulumParameters()
    for name in parameter_names():
        v = variables[name]
        assert (v.get("causality"), v.get("variability")) == ("parameter", "fixed"), name
        assert float(v.find("Real").get("start")) == getattr(defaults, name), name
    for name, start in zip(("theta1_0", "theta2_0", "omega1_0", "omega2_0"), (0, 0.4, 0, 0)):
        v = variables[name]
        assert (v.get("causality"), v.get("variability")) == ("parameter", "fixed"), name
        assert float(v.find("Real").get("start")) == start, name
    assert variables["tau"].get("causality") == "input"
    for name in PendulumState._fields:
        v = variables[name]
        # calculated from the *_0 parameters (listed in InitialUnknowns), not a start value
        assert (v.get("causality"), v.get("initial")) == ("output", "calculated"), name
        assert v.find("Real").get("start") is None, name
    # m1 does not enter the equations (I1 carries the base): not a parameter.
    assert "m1" not in variables
    outputs = [u.get("index") for u in root.find("ModelStructure/Outputs")]
    names = list(variables)
    assert sorted(names[int(i) - 1] for i in outputs) == sorted(
        (*PendulumState._fields, "tau_applied")
    )
    initial = {
        names[int(u.get("index")) - 1]: u.get("dependencies")
        for u in root.find("ModelStructure/InitialUnknowns")
    }
    # the states from their *_0; the applied torque (no dependencies given: on every known)
    assert initial == {
        **{n: f"{names.index(n + '_0') + 1}" for n in PendulumState._fields},
        "tau_applied": None,
    }


def test_outputs_follow_the_initial_state_in_initialization_mode(plant_fmu):
    """An importer that reads outputs before exitInitializationMode (libcosim does)
    must see the initial state it set, not the build-time start values."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(plant_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(plant_fmu))
    fmu = FMU2Slave(
        guid=md.guid, unzipDirectory=unzipped, modelIdentifier="FurutaPendulum", instanceName="init"
    )
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["theta2_0"], vr["omega1_0"]], [0.125, -0.5])
        assert fmu.getReal([vr["theta2"], vr["omega1"]]) == [0.125, -0.5]
        fmu.exitInitializationMode()
        assert fmu.getReal([vr["theta2"], vr["omega1"]]) == [0.125, -0.5]
        fmu.terminate()
    finally:
        fmu.freeInstance()
        import shutil

        shutil.rmtree(unzipped, ignore_errors=True)


@pytest.mark.parametrize("step", [0.01, 0.003, 0.035])
def test_fmu_steps_equal_model_advance(plant_fmu, step):
    """Open loop with random torques: the FMU equals furuta_model.advance."""
    rng = np.random.default_rng(SEED)
    params = PendulumParameters().with_values(m2=0.3, c1=0.01)
    x = PendulumState(0.1, 0.3, -0.5, 1.0)
    with FmuPlant(plant_fmu) as plant:
        plant.initialize(params, x)
        assert_allclose(plant.outputs(), x, rtol=0, atol=0)
        for k in range(50):
            tau = float(rng.uniform(-0.5, 0.5))
            assert plant.do_step(k * step, step, tau)
            x = advance(x, tau, params, step)
            assert_allclose(plant.outputs(), x, rtol=SAME_CODE_RTOL, atol=0)


@pytest.mark.slow
@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"controller": "smc-sat", "theta2_0": -0.15, "omega1_0": 0.5, "theta1_ref": 0.2},
        {"controller": "smc-sgn", "t_end": 3.0, "step": 0.02},
    ],
)
def test_fmu_backend_equals_python_backend(plant_fmu, overrides):
    scenario = make_scenario("demo", **overrides)
    a = simulate(scenario, plant_fmu).frame
    b = simulate(scenario, backend="python").frame
    assert a.shape == b.shape == (scenario.n_steps + 1, 9)
    assert_allclose(a.to_numpy(), b.to_numpy(), rtol=SAME_CODE_RTOL, atol=0)


@pytest.mark.parametrize(
    "name,value",
    [
        ("m2", -1.0),
        ("l1", 0.0),
        ("I2", math.inf),
        ("g", math.nan),
        ("c1", -0.1),
    ],
)
def test_invalid_parameter_refused_at_initialization(plant_fmu, name, value):
    """The refusal reaches the importer's logger at status error and names the parameter."""
    messages, log = _collecting_log()
    with FmuPlant(plant_fmu, log=log) as plant:
        # Bypass PendulumParameters' own check to hit the FMU's.
        params = PendulumParameters()
        object.__setattr__(params, name, value)
        with pytest.raises(FmuError, match=name):
            plant.initialize(params, PendulumState(0, 0.1, 0, 0))
    assert any(status == "error" and name in msg for status, msg in messages), messages


def test_step_after_refused_initialization_is_refused(plant_fmu):
    messages, log = _collecting_log()
    with FmuPlant(plant_fmu, log=log) as plant:
        params = PendulumParameters()
        object.__setattr__(params, "m2", -1.0)
        with pytest.raises(FmuError):
            plant.initialize(params, PendulumState(0, 0.1, 0, 0))
        with pytest.raises(FmuError, match="m2"):
            plant.do_step(0.0, 0.01, 0.0)


def _started(plant_fmu, log):
    plant = FmuPlant(plant_fmu, log=log)
    plant.initialize(PendulumParameters(), PendulumState(0, 0.1, 0, 0))
    return plant


@pytest.mark.parametrize(
    "t,h,tau,expected",
    [
        (0.0, 0.0, 0.0, "step size"),
        (0.0, -0.01, 0.0, "step size"),
        (0.0, math.nan, 0.0, "step size"),
        (0.5, 0.01, 0.0, "currentCommunicationPoint"),
        (0.0, 0.01, math.nan, "tau"),
        (0.0, 0.01, math.inf, "tau"),
        (0.0, 1e300, 0.0, "internal steps"),  # would run forever
        (0.0, 5000.01, 0.0, "internal steps"),
    ],
)
def test_bad_step_refused_with_message(plant_fmu, t, h, tau, expected):
    messages, log = _collecting_log()
    with _started(plant_fmu, log) as plant:
        with pytest.raises(FmuError, match=expected):
            plant.do_step(t, h, tau)
    assert any(status == "error" and expected in msg for status, msg in messages), messages


def test_non_finite_state_discards_the_step(plant_fmu):
    """A torque that overflows the state: fmi2Discard, a message, the state kept."""
    messages, log = _collecting_log()
    with _started(plant_fmu, log) as plant:
        before = plant.outputs()
        assert plant.do_step(0.0, 0.01, 1e300) is False
        assert plant.outputs() == before
    assert any(status == "discard" and "non-finite" in msg for status, msg in messages)


def test_host_survives_many_refusals(plant_fmu, tmp_path):
    """Regression: refusals must not corrupt the host interpreter.

    pythonfmu 0.7 frees the slave's Python objects twice after an exception
    in the slave; a later garbage collection then crashed the host.  The slave
    never raises, so a loop of refusals followed by collections must end
    normally (run in a subprocess so a crash fails this test, not the suite).
    """
    import subprocess
    import sys

    script = tmp_path / "refusals.py"
    script.write_text(f"""
import gc, math
from cosim.fmu import FmuError
from cosim.plant import FmuPlant
from furuta_model import PendulumParameters, PendulumState
quiet = lambda *args: None
for _ in range(100):
    with FmuPlant({str(plant_fmu)!r}, log=quiet) as plant:
        plant.initialize(PendulumParameters(), PendulumState(0, 0.1, 0, 0))
        for t, h, tau in ((0.0, 0.0, 0.0), (1.0, 0.01, 0.0), (0.0, 0.01, math.nan)):
            try:
                plant.do_step(t, h, tau)
            except FmuError:
                pass
    gc.collect()
print("survived")
""")
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip() == "survived"


@pytest.mark.parametrize(
    "t,h,tau",
    [
        (1.0, 0.01, 0.0),  # currentCommunicationPoint off the FMU's time
        (0.0, 0.0, 0.0),  # step size <= 0
        (0.0, 0.01, math.nan),  # non-finite tau
        (0.0, 6000.0, 0.0),  # more than 10^6 internal steps
    ],
)
def test_python_backend_refuses_like_the_fmu(plant_fmu, t, h, tau):
    """The same refusal, with the same message, from the FMU and from its slave in-process."""
    seen = {}
    for name, plant_class in (
        ("fmu", lambda log: FmuPlant(plant_fmu, log=log)),
        ("python", lambda log: PythonPlant(log=log)),
    ):
        messages, log = _collecting_log()
        with plant_class(log) as plant:
            plant.initialize(PendulumParameters(), PendulumState(0, 0.1, 0, 0))
            with pytest.raises(FmuError) as info:
                plant.do_step(t, h, tau)
        assert messages and messages[-1][0] == "error", messages
        seen[name] = (str(info.value), messages[-1][1])
    # The same message to the logger, and the error raised names it.
    assert seen["python"][1] == seen["fmu"][1]
    assert "doStep refused" in seen["fmu"][1]
    for error, message in seen.values():
        assert error.endswith(message)


def test_missing_or_invalid_fmu_file(tmp_path):
    with pytest.raises(FmuError, match="not found"):
        FmuPlant(tmp_path / "nothing.fmu")
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(FmuError, match="cannot read"):
        FmuPlant(bad)


@pytest.mark.parametrize("backend", ["fmu", "python"])
def test_reset_and_new_initialization_repeat_the_first_run(plant_fmu, backend):
    """One instance, several runs: fmi2Reset then initialize gives the first run again."""
    from cosim.loop import run_closed_loop
    from cosim.plant import open_plant

    scenario = make_scenario("demo", t_end=1.0)
    other = make_scenario("demo", t_end=0.5, theta2_0=-0.1, controller="smc-sat")
    with open_plant(backend, plant_fmu) as plant:
        first = run_closed_loop(scenario, plant).frame
        plant.reset()
        run_closed_loop(other, plant)
        plant.reset()
        again = run_closed_loop(scenario, plant).frame
    assert_allclose(again.to_numpy(), first.to_numpy(), rtol=0, atol=0)


def test_fixed_parameter_set_after_initialization_is_refused_and_leaves_the_state(plant_fmu):
    """FMI forbids it: refused at status error, as every edition refuses it, with the
    pendulum unmoved and the value in force still the one read back."""
    from fmpy.fmi1 import FMICallException

    messages, log = _collecting_log()
    with FmuPlant(plant_fmu, log=log) as plant:
        plant.initialize(PendulumParameters(), PendulumState(0, 0.2, 0, 0))
        assert plant.do_step(0.0, 0.01, 0.0)
        before = plant.outputs()
        with pytest.raises(FMICallException, match="fmi2SetReal"):
            plant.slave.setReal([plant.vr["theta2_0"]], [1.0])
        assert messages[-1] == (
            "error",
            "fmi2SetReal refused: theta2_0 is a fixed parameter: "
            "it can be set before initialization ends; nothing set",
        )
        assert plant.outputs() == before
        assert plant.slave.getReal([plant.vr["theta2_0"]]) == [0.2]


# -- the boundary under random input ---------------------------------------------------

BAD_NUMBERS = (0.0, -1.0, math.nan, math.inf, -math.inf)


def _parameter(name):
    default = parameter_info(name)["default"]
    valid = st.floats(0.5 * default, 2.0 * default) if default > 0 else st.floats(0.0, 0.01)
    return st.one_of(valid, valid, valid, valid, st.sampled_from(BAD_NUMBERS))


parameters = st.fixed_dictionaries({name: _parameter(name) for name in parameter_names()})
_state_value = st.one_of(
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.sampled_from((math.nan, math.inf)),
)
states = st.tuples(_state_value, _state_value, _state_value, _state_value)
step_call = st.tuples(
    st.sampled_from(("on time", "on time", "on time", "on time", "late", "early")),
    st.one_of(
        st.floats(1e-4, 0.05),
        st.floats(1e-4, 0.05),
        st.floats(1e-4, 0.05),
        st.sampled_from((0.0, -0.01, math.nan, math.inf)),
    ),
    st.one_of(
        st.floats(-1.0, 1.0),
        st.floats(-1.0, 1.0),
        st.floats(-1.0, 1.0),
        st.sampled_from((math.nan, math.inf, 1e300)),
    ),
)


def _expected_refusal(values: dict, x0) -> str | None:
    """The word the FMU's refusal of this initialization must contain, or None."""
    try:
        PendulumParameters(**values)
    except ParameterError as exc:
        return str(exc).split()[1]  # "parameter NAME ...": the first invalid field
    for name, v in zip(PendulumState._fields, x0):
        if not math.isfinite(v):
            return name
    return None


@seed(20261213)
@settings(
    max_examples=150, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(values=parameters, x0=states, calls=st.lists(step_call, max_size=12))
def test_fmu_boundary(plant_fmu, values, x0, calls):
    messages = []
    log = lambda inst, status, cat, msg: messages.append((status, msg))  # noqa: E731
    params = PendulumParameters.__new__(PendulumParameters)  # unchecked, like an importer's
    for name, v in values.items():
        object.__setattr__(params, name, v)
    refusal = _expected_refusal(values, x0)
    with FmuPlant(plant_fmu, log=log) as plant:
        if refusal is not None:
            with pytest.raises(FmuError, match=refusal):
                plant.initialize(params, PendulumState(*x0))
            assert any(s == "error" and refusal in m for s, m in messages), messages
            with pytest.raises(FmuError, match="initialization refused"):
                plant.do_step(0.0, 0.01, 0.0)
            return
        plant.initialize(params, PendulumState(*x0))
        model = PendulumParameters(**values)
        x, t = tuple(x0), 0.0
        for when, h, tau in calls:
            t_call = t + {"on time": 0.0, "late": 0.5, "early": -0.25}[when]
            messages.clear()
            if not (h > 0 and math.isfinite(h)):
                expected = "step size"
            elif when != "on time":
                expected = "currentCommunicationPoint"
            elif not math.isfinite(tau):
                expected = "tau"
            else:
                expected = None
            if expected is not None:
                with pytest.raises(FmuError, match=expected):
                    plant.do_step(t_call, h, tau)
                assert any(s == "error" and expected in m for s, m in messages), messages
                assert plant.outputs() == x
                continue
            x_new = advance(x, tau, model, h)
            accepted = plant.do_step(t_call, h, tau)
            if all(math.isfinite(v) for v in x_new):
                assert accepted
                assert_allclose(plant.outputs(), x_new, rtol=SAME_CODE_RTOL, atol=0)
                x, t = x_new, t + h
            else:
                assert not accepted
                assert any(s == "discard" and "non-finite" in m for s, m in messages)
                assert plant.outputs() == x


def test_step_before_initialization_is_refused(plant_fmu):
    """Call order: doStep right after instantiation, without initialization."""
    with FmuPlant(plant_fmu, log=lambda *a: None) as plant:
        with pytest.raises(FmuError, match="not initialized"):
            plant.do_step(0.0, 0.01, 0.0)


# -- typed access with a wrong value reference, in a fresh process -------------------------

ROOT = Path(__file__).resolve().parents[2]
ROUNDS = 30  # a double release per round would have corrupted the heap long before
TIMEOUT = 120

_SCRIPT = r"""
import ctypes, json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
from fmpy import calloc, free
path, rounds = sys.argv[1], int(sys.argv[2])
md = read_model_description(path)
folder = extract(path)
real_vr = next(v.valueReference for v in md.modelVariables if v.type == "Real")
messages, statuses = [], set()
def logger(env, name, status, category, message):
    messages.append((status, message.decode()))
callbacks = fmi2CallbackFunctions()
callbacks.logger = fmi2CallbackLoggerTYPE(logger)
callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
for r in range(rounds):
    s = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"i{r}")
    s.instantiate(callbacks=callbacks, loggingOn=True)
    c, dll = s.component, s.dll
    vr_bad = (ctypes.c_uint * 1)(999_999)
    vr_real = (ctypes.c_uint * 1)(real_vr)
    d = (ctypes.c_double * 1)(); i = (ctypes.c_int * 1)(); st = (ctypes.c_char_p * 1)()
    for f, args in ((dll.fmi2GetReal, (c, vr_bad, 1, d)),
                    (dll.fmi2SetReal, (c, vr_bad, 1, d)),
                    (dll.fmi2GetInteger, (c, vr_real, 1, i)),
                    (dll.fmi2SetInteger, (c, vr_real, 1, i)),
                    (dll.fmi2GetBoolean, (c, vr_real, 1, i)),
                    (dll.fmi2SetBoolean, (c, vr_real, 1, i)),
                    (dll.fmi2GetString, (c, vr_real, 1, st)),
                    (dll.fmi2SetString, (c, vr_bad, 1, st))):
        f.restype = ctypes.c_int
        statuses.add(f(*args))
    s.freeInstance()
print(json.dumps({"statuses": sorted(statuses), "messages": messages[:16]}))
"""


@pytest.mark.parametrize("fmu_name", ["FurutaPendulum.fmu", "SmcAnnController.fmu"])
def test_wrong_value_references_are_refused_not_fatal(fmu_name):
    fmu = ROOT / "build" / fmu_name
    if not fmu.is_file():
        pytest.skip(f"{fmu} not built: run 'make fmu'")
    result = subprocess.run(
        [sys.executable, "-c", _SCRIPT, str(fmu), str(ROUNDS)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    out = json.loads(result.stdout.splitlines()[-1])
    # pythonfmu cannot return fmi2Error from Python (it returns OK); the FMU's loader
    # sees the refusal logged at status error (3) and returns fmi2Error: never fatal.
    assert out["statuses"] == [3]
    logged = [m for status, m in out["messages"] if status == 3]
    assert any(
        m.startswith("fmi2GetReal refused: unknown value references [999999]") for m in logged
    ), logged
    assert any(
        m.startswith("fmi2GetString refused: valueReference ") and "not a String variable" in m
        for m in logged
    ), logged
    assert len(logged) >= 8


# -- the same refusals from the working tree's slaves, compared with the FMUs ----------


def _slave_classes():
    from fmu_src.packaging.models import load_slave

    return {
        "FurutaPendulum.fmu": load_slave("FurutaPendulum", 2),
        "SmcAnnController.fmu": load_slave("SmcAnnController", 2),
    }


_KINDS = ("Real", "Integer", "Boolean", "String")


@pytest.mark.parametrize("fmu_name", ["FurutaPendulum.fmu", "SmcAnnController.fmu"])
def test_the_slaves_refuse_and_answer_every_typed_access_like_their_fmus(fmu_name):
    """Every fmi2Get*/fmi2Set* with a valid, an unknown and a wrong-type reference.

    The slave class runs here as pythonfmu's binary calls it; the FMU (its own
    copy of the same code, README) answers the same calls through fmpy in this
    process, which is safe because it refuses instead of raising.  Values,
    and messages with their statuses, must be the same; a refused set changes
    nothing (the valid get after it shows it).
    """
    from cosim.fmu import FmuInstance

    fmu = ROOT / "build" / fmu_name
    if not fmu.is_file():
        pytest.skip(f"{fmu} not built: run 'make fmu'")
    slave = _slave_classes()[fmu_name](instance_name="x", resources=None)
    slave.log_queue.clear()
    logged = []
    inst = FmuInstance(fmu, "x", log=lambda i, status, category, msg: logged.append((status, msg)))
    try:
        by_kind = {k: [vr for vr, v in slave.vars.items() if type(v).__name__ == k] for k in _KINDS}
        real, other = by_kind["Real"][0], by_kind["Integer"] or by_kind["Real"][1:2]
        neutral = {"Real": 1.5, "Integer": 7, "Boolean": True, "String": "s"}
        cases = []
        for kind in _KINDS:
            valid = by_kind[kind][:1]
            wrong = (
                [real] if kind != "Real" else [by_kind["Integer"][0]] if by_kind["Integer"] else []
            )
            for vrs in (valid, [999_999], [*valid, 999_999], wrong):
                if vrs:
                    cases.append((kind, vrs))
        assert other  # the controller has an Integer (variant), the plant more Reals
        for kind, vrs in cases:
            here = getattr(slave, f"get_{kind.lower()}")(vrs)
            status, there = _call(inst, "Get", kind, vrs)
            assert _same(here, there), (kind, vrs, here, there)
            refused_get = any(m.status.name == "error" for m in slave.log_queue)
            getattr(slave, f"set_{kind.lower()}")(vrs, [neutral[kind]] * len(vrs))
            set_status, _ = _call(inst, "Set", kind, vrs, [neutral[kind]] * len(vrs))
            mine = [(m.status.name, m.msg) for m in slave.log_queue]
            slave.log_queue.clear()
            assert mine == logged, (kind, vrs, mine, logged)
            refused_set = len([m for m in mine if m[0] == "error"]) > refused_get
            # A refusal logged at status error is the call's status (FMI 2.0: fmi2Error = 3).
            assert (status, set_status) == (3 if refused_get else 0, 3 if refused_set else 0), (
                kind,
                vrs,
                mine,
            )
            logged.clear()
        # After all the refusals, the valid values are the same on both.
        assert _same(slave.get_real(by_kind["Real"]), inst.slave.getReal(by_kind["Real"]))
    finally:
        inst.close()
        slave.terminate()


_CTYPES = {
    "Real": ctypes.c_double,
    "Integer": ctypes.c_int,
    "Boolean": ctypes.c_int,
    "String": ctypes.c_char_p,
}


def _call(inst, op: str, kind: str, vrs, values=None):
    """fmi2<op><kind> on ``vrs`` through the FMU's binary: (status, values read)."""
    n = len(vrs)
    array = (_CTYPES[kind] * n)()
    if values is not None:
        array[:] = [v.encode() if kind == "String" else v for v in values]
    f = getattr(inst.dll, f"fmi2{op}{kind}")
    f.restype = ctypes.c_int
    status = f(inst.component, (ctypes.c_uint * n)(*vrs), n, array)
    read = [v.decode() if isinstance(v, bytes) else v for v in array[:]]
    if kind == "Boolean":
        read = [bool(v) for v in read]
    return status, read


def _same(a, b) -> bool:
    """Equal lists, NaN equal to NaN (a refused get returns NaN)."""
    import math

    return len(a) == len(b) and all(
        x == y
        or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))
        for x, y in zip(a, b)
    )
