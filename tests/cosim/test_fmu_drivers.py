"""The master's FMU drivers (``cosim.fmu``, ``cosim.plant``) for the FMI 2.0 and 3.0 plants.

What the README promises of a run through an FMU: a refusal of the FMU (a
message at status error, also from calls that return OK) is an error that
names the problem; a discarded step is a divergence (``do_step`` returns
False, the state is kept) and the next valid step goes on normally; the
FMU's messages reach the logger (by default one line ``[instance] status
category: message`` on stderr); ``reset`` plus a new initialization gives
the first run again, also after a refused initialization.  The oracle of
the values is the model package's ``advance`` (the FMUs equal it bit for
bit, README).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from cosim.plant import FmuPlant, PlantError
from furuta_model import PendulumParameters, PendulumState, advance

ROOT = Path(__file__).resolve().parents[2]
FMU3 = ROOT / "build" / "fmi3" / "FurutaPendulum.fmu"
X0 = PendulumState(0.0, 0.2, 0.1, -0.3)


@pytest.fixture(params=["fmi2", "fmi3"])
def fmu(request, plant_fmu):
    if request.param == "fmi2":
        return plant_fmu
    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    return FMU3


def collect():
    messages = []
    return messages, (lambda instance, status, category, msg:
                      messages.append((instance, status, category, msg)))


def _bad(name, value):
    params = PendulumParameters()
    object.__setattr__(params, name, value)   # past the dataclass's own check
    return params


@pytest.mark.parametrize("name,value", [("m2", -1.0), ("c1", -0.5), ("g", math.nan)])
def test_a_refused_initialization_is_an_error_naming_it(fmu, name, value):
    messages, log = collect()
    with FmuPlant(fmu, log=log) as plant:
        with pytest.raises(PlantError, match=name):
            plant.initialize(_bad(name, value), X0)
        assert any(m[1] == "error" and name in m[3] for m in messages), messages
        with pytest.raises(PlantError, match="refused"):
            plant.do_step(0.0, 0.01, 0.0)
        # reset clears the refusal: a valid initialization runs as a fresh instance.
        plant.reset()
        plant.initialize(PendulumParameters(), X0)
        assert plant.outputs() == tuple(X0)
        assert plant.do_step(0.0, 0.01, 0.01)
        assert plant.outputs() == tuple(advance(X0, 0.01, PendulumParameters(), 0.01))


@pytest.mark.parametrize("t,h,tau,needle", [
    (0.5, 0.01, 0.0, "currentCommunicationPoint"),
    (0.01, 0.0, 0.0, "step size"),
    (0.01, 6000.0, 0.0, "step size"),
    (0.01, 0.01, math.nan, "tau"),
])
def test_a_refused_step_is_an_error_naming_it(fmu, t, h, tau, needle):
    """After one step (the FMI 3.0 plant takes its time from its first step, README)."""
    messages, log = collect()
    with FmuPlant(fmu, log=log) as plant:
        plant.initialize(PendulumParameters(), X0)
        assert plant.do_step(0.0, 0.01, 0.0)
        assert plant.outputs() == tuple(advance(X0, 0.0, PendulumParameters(), 0.01))
        with pytest.raises(PlantError, match=needle) as info:
            plant.do_step(t, h, tau)
        assert "plant" in str(info.value)
        assert messages[-1][1] == "error" and needle in messages[-1][3]


def test_a_discarded_step_returns_false_keeps_the_state_and_the_run_goes_on(fmu):
    messages, log = collect()
    with FmuPlant(fmu, log=log) as plant:
        plant.initialize(PendulumParameters(), X0)
        assert plant.do_step(0.0, 0.01, 1e300) is False
        assert plant.outputs() == tuple(X0)
        assert messages[-1][1] == "discard" and "non-finite" in messages[-1][3]
        assert plant.do_step(0.0, 0.01, 0.02) is True
        assert plant.outputs() == tuple(advance(X0, 0.02, PendulumParameters(), 0.01))


def test_reset_and_initialization_repeat_the_first_run(fmu):
    with FmuPlant(fmu, log=collect()[1]) as plant:
        runs = []
        for x0 in (X0, PendulumState(0.1, -0.1, 0.0, 0.0), X0):
            plant.reset()
            plant.initialize(PendulumParameters().with_values(c2=0.002), x0)
            states = [plant.outputs()]
            for k in range(5):
                assert plant.do_step(k * 0.01, 0.01, 0.01 * k)
                states.append(plant.outputs())
            runs.append(states)
        assert runs[2] == runs[0] and runs[1] != runs[0]


def test_the_default_logger_prints_one_line_per_message_on_stderr(fmu, capsys):
    with FmuPlant(fmu, instance_name="pend") as plant:
        plant.initialize(PendulumParameters(), X0)
        assert plant.do_step(0.0, 0.01, 1e300) is False
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("[pend] discard logStatusDiscard: state became non-finite")


def test_fmi3_a_set_refused_with_status_ok_is_an_error_and_is_not_remembered():
    """pythonfmu3 returns OK from a refused set (README, FMI 3.0 plant): the driver must
    turn the refusal message into an error, once."""
    from cosim.fmu import FmuError, open_instance

    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    messages, log = collect()
    with open_instance(FMU3, "plant3", log=log) as inst:
        inst.initialize({"theta2_0": 0.2})
        fixed = inst.port(["theta2_0"])
        with pytest.raises(FmuError, match="theta2_0") as info:
            fixed.set((1.0,))
        assert "plant3" in str(info.value) and messages[-1][1] == "error"
        outputs = inst.port(["theta1", "theta2", "omega1", "omega2"])
        assert outputs.get() == (0.0, 0.2, 0.0, 0.0)
        with pytest.raises(FmuError, match="has no variables no_such_variable"):
            inst.port(["no_such_variable"])


def test_a_missing_or_unreadable_fmu_or_one_without_the_variables_is_an_error(fmu, tmp_path):
    with pytest.raises(PlantError, match="FMU not found"):
        FmuPlant(tmp_path / "none.fmu")
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(PlantError, match="cannot read"):
        FmuPlant(bad)
    controller = ROOT / "build" / "SmcAnnController.fmu"
    with pytest.raises(PlantError, match="lacks the variables"):
        FmuPlant(controller)


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_each_driver_names_what_is_wrong_with_the_fmu(version, plant_fmu, tmp_path):
    """The FMI 2.0 and 3.0 instance classes, opened directly."""
    from cosim.fmu import FmuError, FmuInstance, Fmu3Instance

    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    cls, good = (FmuInstance, plant_fmu) if version == "fmi2" else (Fmu3Instance, FMU3)
    missing = tmp_path / "none.fmu"
    with pytest.raises(FmuError, match=f"FMU not found: {missing}"):
        cls(missing, "p")
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"not a zip")
    with pytest.raises(FmuError, match=f"cannot read {bad}"):
        cls(bad, "p")
    with pytest.raises(FmuError, match=f"{good} lacks the variables x, y"):
        cls(good, "p", required=("theta1", "x", "y"))
    inst = cls(good, "p", log=collect()[1], required=("theta1",))
    with inst:
        assert inst.name == "p"
        inst.initialize({"theta2_0": 0.25})
        assert inst.port(["theta2", "theta1"]).get() == (0.25, 0.0)
        assert inst.do_step(0.0, 0.01) is True
        with pytest.raises(FmuError, match="p has no variables nope"):
            inst.initialize({"nope": 1.0})


def test_fmi3_interfaces_are_checked(plant_fmu):
    from cosim.fmu import FmuError, Fmu3Instance

    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    with pytest.raises(ValueError, match="unknown interface 'co-sim'"):
        Fmu3Instance(FMU3, "p", interface="co-sim")
    with pytest.raises(FmuError, match="has no Model Exchange interface"):
        Fmu3Instance(plant_fmu, "p", interface="model-exchange")
    with Fmu3Instance(FMU3, "me", log=collect()[1], interface="model-exchange") as inst:
        assert inst.interface == "model-exchange"
        assert inst.model_description.fmiVersion == "3.0"


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_the_logger_callback_takes_any_c_strings_and_status(version, plant_fmu):
    """A foreign FMU may log invalid UTF-8, NULL strings or a status beyond fatal.

    The callback runs inside the FMU's call, so it must never raise: bytes
    that are not UTF-8 become U+FFFD, NULL becomes "", an unknown status is
    shown as its number.  The callback called here is the very function
    object the driver handed to the FMU at instantiation.
    """
    from cosim.fmu import Fmu3Instance, FmuInstance

    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    messages, log = collect()
    if version == "fmi2":
        inst = FmuInstance(plant_fmu, "p", log=log)
        callback = lambda status, category, message: inst._callbacks.logger(  # noqa: E731
            inst._callbacks.componentEnvironment, b"inst \xff", status, category, message)
        instance = "inst \ufffd"
    else:
        inst = Fmu3Instance(FMU3, "p", log=log)
        callback = lambda status, category, message: inst._logger(  # noqa: E731
            None, status, category, message)
        instance = "p"
    with inst:
        callback(3, b"cat \xfe", b"msg \xff")
        assert messages[-1] == (instance, "error", "cat \ufffd", "msg \ufffd")
        assert (inst.last_status, inst.last_message) == ("error", "msg \ufffd")
        callback(9, None, None)
        assert messages[-1][1:] == ("9", "", "")
        assert (inst.last_status, inst.last_message) == ("9", "")
        if version == "fmi2":
            inst._callbacks.logger(inst._callbacks.componentEnvironment, None, 1, b"c", b"m")
            assert messages[-1] == ("", "warning", "c", "m")


def _drive(plant, messages):
    """A refused initialization, a reset, a discarded and a refused step; what was logged
    and raised after each call."""
    seen = []

    def call(f, *args):
        try:
            result = f(*args)
        except PlantError as exc:
            result = ("PlantError", exc)
        seen.append((result, list(messages)))
        messages.clear()
        return result

    error = call(plant.initialize, _bad("m2", -1.0), X0)
    call(plant.reset)
    call(plant.initialize, PendulumParameters(), X0)
    call(plant.do_step, 0.0, 0.01, 1e300)
    call(plant.do_step, 0.5, 0.01, 0.0)
    return seen, error


def test_the_python_backend_logs_and_refuses_like_the_fmu(plant_fmu):
    """PythonPlant (the slave class in this process) forwards each message as the FMU
    backend does: default instance name ``plant``, status, category and text; a message
    at status error is a PlantError naming the problem."""
    from cosim.plant import PythonPlant

    runs = {}
    for backend, make in (("fmu", lambda log: FmuPlant(plant_fmu, log=log)),
                          ("python", lambda log: PythonPlant(log=log))):
        messages, log = collect()
        with make(log) as plant:
            runs[backend] = _drive(plant, messages)
    (python_calls, python_error), (fmu_calls, _) = runs["python"], runs["fmu"]
    assert [m for _, m in python_calls] == [m for _, m in fmu_calls]
    assert [r for r, _ in python_calls[1:4]] == [r for r, _ in fmu_calls[1:4]]
    init_message = fmu_calls[0][1]
    assert len(init_message) == 1
    instance, status, category, text = init_message[0]
    assert (instance, status, category) == ("plant", "error", "logStatusError")
    assert text.startswith("initialization refused:") and "m2" in text
    assert python_error[0] == "PlantError" and str(python_error[1]) == text
    assert fmu_calls[3][1][0][1:3] == ("discard", "logStatusDiscard")
    assert python_calls[4][0][0] == "PlantError"
    assert "currentCommunicationPoint" in str(python_calls[4][0][1])


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_each_instance_gets_its_own_messages(version, plant_fmu):
    """Several instances in one process (the system master's plant and controller):
    a refusal reaches the logger of the instance that refused, and is raised there.

    fmpy's FMI 2.0 logging goes through a native proxy that holds one logger per
    process; a driver that registered one logger per instance sent every
    message to the newest instance, and the refused initialization of the older
    one went unnoticed.
    """
    from cosim.fmu import FmuError, open_instance

    path = plant_fmu if version == "fmi2" else FMU3
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu'")
    got = {"a": [], "b": [], "c": []}
    a = open_instance(path, "a", log=lambda *m: got["a"].append(m))
    b = open_instance(path, "b", log=lambda *m: got["b"].append(m))
    with a, b:
        with pytest.raises(FmuError, match="^a: initialization refused: parameter m2"):
            a.initialize({"m2": -1.0})
        assert got["b"] == [] and [m[0] for m in got["a"]] == ["a"]
        with open_instance(path, "c", log=lambda *m: got["c"].append(m)) as c:
            with pytest.raises(FmuError, match="^b: initialization refused: parameter l1"):
                b.initialize({"l1": 0.0})
            c.initialize({})
        assert got["c"] == [] and len(got["b"]) == 1 and len(got["a"]) == 1
        with pytest.raises(FmuError, match="^a: .*refused"):
            a.do_step(0.0, 0.01)            # c is closed: a's messages still reach a
        assert len(got["a"]) == 2 and got["a"][-1][1] == "error"


def test_fmi2_messages_reach_the_logger_from_the_first_instance_and_none_is_kept_after_close(
        plant_fmu):
    """The dispatcher of FMI 2.0 messages (see the test above) is made with the first
    instance of a process and forgets an instance when it is closed; a message for an
    instance that is gone is dropped, never raised into the FMU's call."""
    import cosim.fmu.fmi2 as fmu_module   # the FMI 2.0 dispatcher
    from cosim.fmu import FmuError, FmuInstance

    # As in a fresh process.  Not restored: fmpy's native proxy keeps the dispatcher
    # made here, which must stay alive for the rest of the process.
    fmu_module._FMI2_DISPATCHER = None
    before = dict(fmu_module._FMI2_LOGGERS)
    got = []
    with FmuInstance(plant_fmu, "first", log=lambda *m: got.append(m)) as inst:
        assert fmu_module._FMI2_DISPATCHER is not None
        with pytest.raises(FmuError, match="^first: initialization refused"):
            inst.initialize({"m2": -2.0})
        environment = inst._callbacks.componentEnvironment
    assert len(got) == 1 and got[0][0] == "first"
    assert fmu_module._FMI2_LOGGERS == before
    fmu_module._fmi2_dispatch(environment, b"first", 3, b"c", b"late message")
    assert len(got) == 1
