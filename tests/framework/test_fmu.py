"""The plant FMU under fmpy: validation, interface, equality with the model, refusals.

Oracles: fmpy's own modelDescription validator; the in-process model package
(furuta_model.advance), which the FMU must reproduce bit for bit since it runs
the same code; and the slave class run without FMI (the python backend).
"""

from __future__ import annotations

import math
import zipfile
from xml.etree import ElementTree

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cosim.config import make_scenario
from cosim.plant import FmuPlant, PlantError, PythonPlant
from cosim.api import simulate
from furuta_model import PendulumParameters, PendulumState, advance, parameter_names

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
    assert sorted(names[int(i) - 1] for i in outputs) == \
        sorted((*PendulumState._fields, "tau_applied"))
    initial = {names[int(u.get("index")) - 1]: u.get("dependencies")
               for u in root.find("ModelStructure/InitialUnknowns")}
    # the states from their *_0; the applied torque (no dependencies given: on every known)
    assert initial == {**{n: f"{names.index(n + '_0') + 1}" for n in PendulumState._fields},
                       "tau_applied": None}


def test_outputs_follow_the_initial_state_in_initialization_mode(plant_fmu):
    """An importer that reads outputs before exitInitializationMode (libcosim does)
    must see the initial state it set, not the build-time start values."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(plant_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(plant_fmu))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="FurutaPendulum",
                    instanceName="init")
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
@pytest.mark.parametrize("overrides", [
    {},
    {"controller": "smc-sat", "theta2_0": -0.15, "omega1_0": 0.5, "theta1_ref": 0.2},
    {"controller": "smc-sgn", "t_end": 3.0, "step": 0.02},
])
def test_fmu_backend_equals_python_backend(plant_fmu, overrides):
    scenario = make_scenario("demo", **overrides)
    a = simulate(scenario, plant_fmu).frame
    b = simulate(scenario, backend="python").frame
    assert a.shape == b.shape == (scenario.n_steps + 1, 9)
    assert_allclose(a.to_numpy(), b.to_numpy(), rtol=SAME_CODE_RTOL, atol=0)


@pytest.mark.parametrize("name,value", [
    ("m2", -1.0), ("l1", 0.0), ("I2", math.inf), ("g", math.nan), ("c1", -0.1),
])
def test_invalid_parameter_refused_at_initialization(plant_fmu, name, value):
    """The refusal reaches the importer's logger at status error and names the parameter."""
    messages, log = _collecting_log()
    with FmuPlant(plant_fmu, log=log) as plant:
        # Bypass PendulumParameters' own check to hit the FMU's.
        params = PendulumParameters()
        object.__setattr__(params, name, value)
        with pytest.raises(PlantError, match=name):
            plant.initialize(params, PendulumState(0, 0.1, 0, 0))
    assert any(status == "error" and name in msg for status, msg in messages), messages


def test_step_after_refused_initialization_is_refused(plant_fmu):
    messages, log = _collecting_log()
    with FmuPlant(plant_fmu, log=log) as plant:
        params = PendulumParameters()
        object.__setattr__(params, "m2", -1.0)
        with pytest.raises(PlantError):
            plant.initialize(params, PendulumState(0, 0.1, 0, 0))
        with pytest.raises(PlantError, match="m2"):
            plant.do_step(0.0, 0.01, 0.0)


def _started(plant_fmu, log):
    plant = FmuPlant(plant_fmu, log=log)
    plant.initialize(PendulumParameters(), PendulumState(0, 0.1, 0, 0))
    return plant


@pytest.mark.parametrize("t,h,tau,expected", [
    (0.0, 0.0, 0.0, "step size"),
    (0.0, -0.01, 0.0, "step size"),
    (0.0, math.nan, 0.0, "step size"),
    (0.5, 0.01, 0.0, "currentCommunicationPoint"),
    (0.0, 0.01, math.nan, "tau"),
    (0.0, 0.01, math.inf, "tau"),
    (0.0, 1e300, 0.0, "internal steps"),   # would run forever
    (0.0, 5000.01, 0.0, "internal steps"),
])
def test_bad_step_refused_with_message(plant_fmu, t, h, tau, expected):
    messages, log = _collecting_log()
    with _started(plant_fmu, log) as plant:
        with pytest.raises(PlantError, match=expected):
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
from cosim.plant import FmuPlant, PlantError
from furuta_model import PendulumParameters, PendulumState
quiet = lambda *args: None
for _ in range(100):
    with FmuPlant({str(plant_fmu)!r}, log=quiet) as plant:
        plant.initialize(PendulumParameters(), PendulumState(0, 0.1, 0, 0))
        for t, h, tau in ((0.0, 0.0, 0.0), (1.0, 0.01, 0.0), (0.0, 0.01, math.nan)):
            try:
                plant.do_step(t, h, tau)
            except PlantError:
                pass
    gc.collect()
print("survived")
""")
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip() == "survived"


@pytest.mark.parametrize("t,h,tau", [
    (1.0, 0.01, 0.0),            # currentCommunicationPoint off the FMU's time
    (0.0, 0.0, 0.0),             # step size <= 0
    (0.0, 0.01, math.nan),       # non-finite tau
    (0.0, 6000.0, 0.0),          # more than 10^6 internal steps
])
def test_python_backend_refuses_like_the_fmu(plant_fmu, t, h, tau):
    """The same refusal, with the same message, from the FMU and from its slave in-process."""
    seen = {}
    for name, plant_class in (("fmu", lambda log: FmuPlant(plant_fmu, log=log)),
                              ("python", lambda log: PythonPlant(log=log))):
        messages, log = _collecting_log()
        with plant_class(log) as plant:
            plant.initialize(PendulumParameters(), PendulumState(0, 0.1, 0, 0))
            with pytest.raises(PlantError) as info:
                plant.do_step(t, h, tau)
        assert messages and messages[-1][0] == "error", messages
        seen[name] = (str(info.value), messages[-1][1])
    # The same message to the logger, and the error raised names it.
    assert seen["python"][1] == seen["fmu"][1]
    assert "doStep refused" in seen["fmu"][1]
    for error, message in seen.values():
        assert error.endswith(message)


def test_missing_or_invalid_fmu_file(tmp_path):
    with pytest.raises(PlantError, match="not found"):
        FmuPlant(tmp_path / "nothing.fmu")
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(PlantError, match="cannot read"):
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


def test_fixed_parameter_set_after_initialization_leaves_the_state(plant_fmu):
    """FMI forbids it and pythonfmu does not stop it: it must not move the pendulum."""
    with FmuPlant(plant_fmu) as plant:
        plant.initialize(PendulumParameters(), PendulumState(0, 0.2, 0, 0))
        assert plant.do_step(0.0, 0.01, 0.0)
        before = plant.outputs()
        plant.slave.setReal([plant.vr["theta2_0"]], [1.0])
        assert plant.outputs() == before
