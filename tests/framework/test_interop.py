"""The plant FMU in the FMI ecosystem: checkers, modelDescription, other importers, state.

Oracles: two independent offline checkers (fmpy's validator and
fmu-manipulation-toolbox's ``fmutool -check``); a second importer (libcosim,
the Open Simulation Platform's C++ engine, through libcosimpy) against the
first (fmpy); the in-process model package; and the FMU's own first pass for
rollback, replay and reset.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from furuta_fmi.units import UNIT_DEFINITIONS
from furuta_model import PendulumParameters, PendulumState, advance
from numpy.testing import assert_allclose

from cosim.plant import FmuPlant
from cosim.variables import PLANT_OUTPUTS

# Every importer runs the same slave code in the same interpreter: results
# agree to the last bit; 1e-12 is the bound for "the same states".
SAME_CODE_RTOL = 1e-12
# libcosim keeps time in integer nanoseconds and hands the FMU step sizes that
# differ from 0.01 s by a few ulp (seen: 0.009999999999999981 to
# 0.010000000000000009, differences of converted time points); over 300 steps
# the states then drift apart by ~2e-13 absolute (measured 1.8e-13).
LIBCOSIM_ATOL = 1e-12
SEED = 314159
STEP = 0.01


def _root(fmu: Path) -> ElementTree.Element:
    with zipfile.ZipFile(fmu) as z:
        return ElementTree.fromstring(z.read("modelDescription.xml"))


def _torques(n: int) -> list[float]:
    rng = np.random.default_rng(SEED)
    return [float(v) for v in rng.uniform(-0.05, 0.05, n)]


def _reference(x0: PendulumState, params: PendulumParameters, torques) -> np.ndarray:
    """States after each step, from the model package (tau held per step)."""
    x, out = tuple(x0), []
    for tau in torques:
        x = advance(x, tau, params, STEP)
        out.append(x)
    return np.array(out)


# -- offline checkers and the modelDescription ---------------------------------


def test_fmutool_check_reports_nothing(plant_fmu):
    fmutool = shutil.which("fmutool", path=str(Path(sys.executable).parent))
    if fmutool is None:
        pytest.skip("fmutool (fmu-manipulation-toolbox) is not installed")
    p = subprocess.run(
        [fmutool, "-input", str(plant_fmu), "-check"], capture_output=True, text=True, timeout=120
    )
    text = p.stdout + p.stderr
    assert p.returncode == 0, text
    assert "compliant with FMI-2.0" in text
    assert "No semantic error" in text
    problems = [
        line
        for line in text.splitlines()
        if line.split("|")[0].strip() in ("WARNING", "ERROR", "CRITICAL")
    ]
    assert problems == [], text


def test_every_real_has_a_defined_si_unit_and_a_description(plant_fmu):
    root = _root(plant_fmu)
    assert root.get("description")
    defined = {u.get("name"): u.find("BaseUnit").attrib for u in root.iter("Unit")}
    for unit, exponents in defined.items():
        assert {k: int(v) for k, v in exponents.items()} == UNIT_DEFINITIONS[unit], unit
    for var in root.iter("ScalarVariable"):
        assert var.get("description"), var.get("name")
        unit = var.find("Real").get("unit")
        assert unit in defined, (var.get("name"), unit)
    units = {v.get("name"): v.find("Real").get("unit") for v in root.iter("ScalarVariable")}
    assert units["tau"] == "N.m"
    assert units["theta2"] == "rad" and units["omega2"] == "rad/s"
    assert units["I1"] == "kg.m2" and units["c1"] == "N.m.s/rad" and units["g"] == "m/s2"


def test_default_experiment_capabilities_and_structure(plant_fmu):
    root = _root(plant_fmu)
    de = root.find("DefaultExperiment")
    assert (float(de.get("startTime")), float(de.get("stopTime")), float(de.get("stepSize"))) == (
        0.0,
        10.0,
        0.01,
    )
    cs = root.find("CoSimulation")
    assert cs.get("canGetAndSetFMUstate") == "true"
    assert cs.get("canSerializeFMUstate") == "true"
    names = [v.get("name") for v in root.iter("ScalarVariable")]
    outputs = root.find("ModelStructure/Outputs")
    deps = {names[int(u.get("index")) - 1]: u.get("dependencies") for u in outputs}
    assert sorted(deps) == sorted((*PLANT_OUTPUTS, "tau_applied"))
    # The states have no direct feedthrough from tau; the applied torque is tau, limited.
    assert all(deps[n] == "" for n in PLANT_OUTPUTS)
    assert deps["tau_applied"] == str(names.index("tau") + 1)


def test_guid_is_a_function_of_the_content(plant_fmu, tmp_path):
    """Rebuilding unchanged sources gives the same GUID (tools cache FMUs by GUID)."""
    subprocess.run(
        [sys.executable, "-m", "fmu_src.packaging.build", "--dest", str(tmp_path)],
        check=True,
        capture_output=True,
        timeout=300,
        cwd=Path(__file__).resolve().parents[2],
    )
    assert _root(tmp_path / "FurutaPendulum.fmu").get("guid") == _root(plant_fmu).get("guid")


# -- other importers ----------------------------------------------------------


def test_fmpy_simulate_fmu_with_input_and_start_values(plant_fmu):
    from fmpy import simulate_fmu

    n = 200
    torques = _torques(n + 1)
    signal = np.array(
        list(zip(np.arange(n + 1) * STEP, torques)),
        dtype=[("time", np.float64), ("tau", np.float64)],
    )
    start = {"theta2_0": 0.25, "omega1_0": -0.3, "m2": 0.4, "c2": 0.002}
    result = simulate_fmu(
        str(plant_fmu),
        start_time=0.0,
        stop_time=n * STEP,
        output_interval=STEP,
        input=signal,
        start_values=start,
        output=list(PLANT_OUTPUTS),
    )
    params = PendulumParameters().with_values(m2=0.4, c2=0.002)
    x0 = PendulumState(0.0, 0.25, -0.3, 0.0)
    expected = _reference(x0, params, torques[:n])
    got = np.array([[row[name] for name in PLANT_OUTPUTS] for row in result])
    assert_allclose(result["time"], np.arange(n + 1) * STEP, rtol=0, atol=1e-12)
    assert_allclose(got[0], x0, rtol=0, atol=0)
    assert_allclose(got[1:], expected, rtol=SAME_CODE_RTOL, atol=0)


def _fmpy_run(fmu, x0, params, torques) -> np.ndarray:
    out = []
    with FmuPlant(fmu) as plant:
        plant.initialize(params, x0)
        for k, tau in enumerate(torques):
            assert plant.do_step(k * STEP, STEP, tau)
            out.append(plant.outputs())
    return np.array(out)


@pytest.mark.slow
def test_libcosim_gives_the_states_of_fmpy(plant_fmu):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    n = 300
    torques = _torques(n)
    params = PendulumParameters().with_values(l2=0.25, c1=0.005)
    x0 = PendulumState(0.1, 0.3, 0.0, -0.2)
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(round(STEP * 1e9))  # [ns]
    slave = CosimLocalSlave(fmu_path=str(plant_fmu), instance_name="plant")
    index = execution.add_local_slave(slave)
    vr = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    for name, value in {
        "l2": 0.25,
        "c1": 0.005,
        "theta1_0": 0.1,
        "theta2_0": 0.3,
        "omega2_0": -0.2,
    }.items():
        execution.real_initial_value(index, vr[name], value)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    override = CosimManipulator.create_override()
    execution.add_manipulator(override)
    out_vr = [vr[name] for name in PLANT_OUTPUTS]
    got = []
    for tau in torques:
        override.slave_real_values(index, [vr["tau"]], [tau])
        assert execution.step()
        got.append(observer.last_real_values(index, out_vr))
    assert_allclose(
        np.array(got),
        _fmpy_run(plant_fmu, x0, params, torques),
        rtol=SAME_CODE_RTOL,
        atol=LIBCOSIM_ATOL,
    )
    assert_allclose(
        np.array(got), _reference(x0, params, torques), rtol=SAME_CODE_RTOL, atol=LIBCOSIM_ATOL
    )


# -- several instances, state, reset ---------------------------------------------


def test_two_instances_in_one_process_stay_independent(plant_fmu):
    n = 100
    ta, tb = _torques(n), [-t for t in _torques(n)]
    pa, pb = PendulumParameters(), PendulumParameters().with_values(m2=0.3, l1=0.08)
    xa, xb = PendulumState(0, 0.2, 0, 0), PendulumState(0.5, -0.1, 1.0, 0)
    got_a, got_b = [], []
    with FmuPlant(plant_fmu, "a") as a, FmuPlant(plant_fmu, "b") as b:
        a.initialize(pa, xa)
        b.initialize(pb, xb)
        for k in range(n):  # interleaved steps
            assert a.do_step(k * STEP, STEP, ta[k])
            assert b.do_step(k * STEP, STEP, tb[k])
            got_a.append(a.outputs())
            got_b.append(b.outputs())
    assert_allclose(np.array(got_a), _reference(xa, pa, ta), rtol=SAME_CODE_RTOL, atol=0)
    assert_allclose(np.array(got_b), _reference(xb, pb, tb), rtol=SAME_CODE_RTOL, atol=0)


def _steps(plant, k0, torques):
    out = []
    for k, tau in enumerate(torques, start=k0):
        assert plant.do_step(k * STEP, STEP, tau)
        out.append(plant.outputs())
    return out


def test_rollback_and_replay_from_a_serialized_state_are_bit_for_bit(plant_fmu):
    torques = _torques(100)
    params = PendulumParameters().with_values(c2=0.01)
    with FmuPlant(plant_fmu, "first") as plant:
        plant.initialize(params, PendulumState(0, 0.3, 0, 0))
        _steps(plant, 0, torques[:40])
        fmu = plant.slave
        state = fmu.getFMUstate()
        blob = fmu.serializeFMUstate(state)
        first = _steps(plant, 40, torques[40:])
        fmu.setFMUstate(state)  # rollback to t = 0.4 s, internal time included
        again = _steps(plant, 40, torques[40:])
        fmu.freeFMUstate(state)
    assert again == first
    with FmuPlant(plant_fmu, "replay") as other:
        # A fresh instance, initialized otherwise, takes the whole state from the bytes.
        other.initialize(PendulumParameters(), PendulumState(0, 0, 0, 0))
        fmu = other.slave
        restored = fmu.deSerializeFMUstate(blob)
        fmu.setFMUstate(restored)
        fmu.freeFMUstate(restored)
        replay = _steps(other, 40, torques[40:])
    assert replay == first


def test_restored_state_keeps_the_time_check(plant_fmu):
    """The internal time is part of the state: after a rollback, t must match it."""
    from cosim.fmu import FmuError

    with FmuPlant(plant_fmu, log=lambda *a: None) as plant:
        plant.initialize(PendulumParameters(), PendulumState(0, 0.1, 0, 0))
        fmu = plant.slave
        state = fmu.getFMUstate()
        _steps(plant, 0, [0.0] * 5)
        fmu.setFMUstate(state)
        fmu.freeFMUstate(state)
        with pytest.raises(FmuError, match="currentCommunicationPoint"):
            plant.do_step(5 * STEP, STEP, 0.0)
        assert plant.do_step(0.0, STEP, 0.0)
