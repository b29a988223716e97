"""The master's FMU drivers (``cosim.fmu``, and ``cosim.plant``'s FMU plant) for FMI 2.0 and 3.0.

What ``cosim.fmu`` promises any FMU, also where the project's FMUs never go.
The project's FMUs always answer OK to a get or a set and never fail a
reset, so a driver's error paths would stay unseen with them alone.  Here
the FMI function a port or a reset calls is replaced by a stand-in that
returns a chosen status, and the driver's answer is checked against its
docstrings: a status above warning is :class:`cosim.fmu.FmuError` naming the
instance, the call, the status and the FMU's last message; warning and OK
are not errors; the FMI 3.0 driver also raises on a refusal logged at
status error behind an OK (pythonfmu3 cannot return another status), once.
And what a host may rely on in the calls the driver makes: the start time
reaches the FMU, the FMU is asked to log, Terminate is called only on an
initialized instance, an FMI 3.0 Co-Simulation instance promises no
rollback (``noSetFMUStatePriorToCurrentPoint``).

On the project's FMI 2.0 and 3.0 plants, what the README promises of a run
through an FMU: a refusal of the FMU (a message at status error, also from
calls that return OK) is an error that names the problem; a discarded step
is a divergence (``do_step`` returns False, the state is kept) and the next
valid step goes on normally; the FMU's messages reach the logger (by default
one line ``[instance] status category: message`` on stderr); ``reset`` plus
a new initialization gives the first run again, also after a refused
initialization.  The oracle of the values is the model package's ``advance``
(the FMUs equal it bit for bit, README).
"""

from __future__ import annotations

import math
import os
import shutil
import zipfile
from pathlib import Path

import pytest
from furuta_model import PendulumParameters, PendulumState, advance

import cosim.fmu.common as fmu_module  # the caches shared by both FMI versions
from cosim.fmu import (
    Float64Port,
    Fmu3Instance,
    FmuError,
    FmuInstance,
    RealPort,
    fmi_version,
    open_instance,
    release_extracted,
)
from cosim.plant import FmuPlant

ROOT = Path(__file__).resolve().parents[2]
FMU2 = ROOT / "build" / "FurutaPendulum.fmu"
FMU3 = ROOT / "build" / "fmi3" / "FurutaPendulum.fmu"
STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]


def quiet(*_):
    pass


@pytest.fixture(params=["fmi2", "fmi3"])
def fmu(request) -> Path:
    """The plant FMU of each FMI version (the fixtures plant_fmu and plant_fmu3)."""
    return request.getfixturevalue("plant_fmu" if request.param == "fmi2" else "plant_fmu3")


@pytest.fixture
def instance(request, fmu):
    """An instance of each plant FMU (its driver chosen by the version of ``fmu``)."""
    cls = FmuInstance if request.node.callspec.params["fmu"] == "fmi2" else Fmu3Instance
    with cls(fmu, "p", log=quiet) as inst:
        yield inst


def test_a_fresh_instance_has_no_message_and_its_own_classes(instance):
    assert (instance.last_message, instance.last_status) == ("", "")
    assert instance.slave.instanceName == "p"
    if isinstance(instance, Fmu3Instance):
        from fmpy.fmi3 import FMU3Slave

        assert type(instance.slave) is FMU3Slave and instance.interface == "co-simulation"
        assert isinstance(instance.port(["tau"]), Float64Port)
    else:
        from fmpy.fmi2 import FMU2Slave

        assert type(instance.slave) is FMU2Slave
        assert isinstance(instance.port(["tau"]), RealPort)


@pytest.mark.parametrize("status", range(7))
def test_check_names_the_instance_the_call_the_status_and_the_message(instance, status):
    if status <= 1:
        instance.check("fmiXCall", status)  # OK and warning are no errors
        return
    label = STATUS[status] if status < len(STATUS) else str(status)
    with pytest.raises(FmuError) as info:
        instance.check("fmiXCall", status)
    assert str(info.value) == f"p: fmiXCall returned {label}"
    instance.last_message = "the reason"
    with pytest.raises(FmuError) as info:
        instance.check("fmiXCall", status)
    assert str(info.value) == f"p: fmiXCall returned {label}: the reason"


@pytest.mark.parametrize("logged", ["error", "fatal"])
def test_fmi3_an_ok_behind_a_logged_refusal_is_an_error_once(logged):
    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    with Fmu3Instance(FMU3, "p", log=quiet) as inst:
        inst.last_status, inst.last_message = logged, "refused: why"
        with pytest.raises(FmuError) as info:
            inst.check("fmi3SetFloat64", 0)
        assert str(info.value) == "p: fmi3SetFloat64 returned ok: refused: why"
        assert inst.last_status == ""
        inst.check("fmi3SetFloat64", 0)  # remembered once only
        inst.last_status = "warning"
        inst.check("fmi3SetFloat64", 1)


@pytest.mark.parametrize("status", [0, 1, 2, 3, 4])
def test_a_port_raises_for_a_status_above_warning_naming_the_call(instance, status, monkeypatch):
    fmi = "fmi2" if isinstance(instance, FmuInstance) else "fmi3"
    kind = "Real" if fmi == "fmi2" else "Float64"
    port = instance.port(["theta1", "theta2"])
    monkeypatch.setattr(port, "_get", lambda *args: status)  # stands in for fmiXGetReal
    monkeypatch.setattr(port, "_set", lambda *args: status)
    instance.last_message = ""
    if status <= 1:
        assert len(port.get()) == 2
        port.set((0.0, 0.0))
        return
    for call, act in ((f"{fmi}Get{kind}", port.get), (f"{fmi}Set{kind}", lambda: port.set((1, 2)))):
        with pytest.raises(FmuError) as info:
            act()
        assert str(info.value) == f"p: {call} returned {STATUS[status]}"


def test_a_failed_reset_is_an_error_and_reset_forgets_the_last_message(instance, monkeypatch):
    fmi = "fmi2" if isinstance(instance, FmuInstance) else "fmi3"
    instance.last_message, instance.last_status = "old news", "error"
    instance.reset()
    assert (instance.last_message, instance.last_status) == ("", "")
    monkeypatch.setattr(instance.dll, f"{fmi}Reset", lambda component: 3)
    with pytest.raises(FmuError) as info:
        instance.reset()
    assert str(info.value) == f"p: {fmi}Reset returned error"


def _spy(monkeypatch, obj, name):
    calls = []
    real = getattr(obj, name)

    def spy(*args, **kwargs):
        calls.append((args, kwargs))
        return real(*args, **kwargs)

    monkeypatch.setattr(obj, name, spy)
    return calls


def test_terminate_is_called_on_an_initialized_instance_only(instance, monkeypatch):
    terminated = _spy(monkeypatch, instance.slave, "terminate")
    freed = _spy(monkeypatch, instance.slave, "freeInstance")
    instance.initialize({"theta2_0": 0.1})
    instance.reset()  # back to instantiated: no Terminate allowed
    instance.close()
    assert (len(terminated), len(freed)) == (0, 1)


def test_close_terminates_after_initialization_and_is_idempotent(instance, monkeypatch):
    terminated = _spy(monkeypatch, instance.slave, "terminate")
    freed = _spy(monkeypatch, instance.slave, "freeInstance")
    instance.initialize({"theta2_0": 0.1})
    instance.close()
    instance.close()
    assert (len(terminated), len(freed)) == (1, 1)


def test_a_fresh_instance_is_freed_without_terminate(instance, monkeypatch):
    terminated = _spy(monkeypatch, instance.slave, "terminate")
    instance.close()
    assert terminated == []


@pytest.mark.parametrize("start", [None, 2.5])
def test_the_start_time_reaches_the_fmu(instance, monkeypatch, start):
    if isinstance(instance, FmuInstance):
        calls = _spy(monkeypatch, instance.slave, "setupExperiment")
    else:
        calls = _spy(monkeypatch, instance.slave, "enterInitializationMode")
    if start is None:
        instance.initialize({})
    else:
        instance.initialize({}, start_time=start)
    assert calls == [((), {"startTime": 0.0 if start is None else start})]


def test_initialization_is_not_refused_for_a_message_logged_before_it(instance):
    """A refusal logged by an earlier call (a bad get) is not one of initialization."""
    instance.last_message, instance.last_status = "an earlier refusal", "error"
    instance.initialize({"theta2_0": 0.3})
    assert instance.port(["theta2"]).get() == (0.3,)


def test_initialization_sets_reals_and_refuses_unknown_names(instance):
    with pytest.raises(FmuError) as info:
        instance.initialize({"theta2_0": 0.3, "nope": 1.0, "nix": 2.0})
    assert str(info.value) == "p has no variables nope, nix"
    with pytest.raises(FmuError) as info:
        instance.port(["theta1", "nope", "nix"])
    assert str(info.value) == "p has no variables nope, nix"


def test_fmi3_initialization_refuses_what_is_not_float64_or_int32(monkeypatch):
    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    with Fmu3Instance(FMU3, "p", log=quiet) as inst:
        monkeypatch.setitem(inst.types, "m2", "Int64")  # as a foreign FMU would declare
        monkeypatch.setitem(inst.types, "c1", "Boolean")
        with pytest.raises(FmuError) as info:
            inst.initialize({"theta2_0": 0.1, "m2": 1, "c1": 0.0})
        assert str(info.value) == "p: m2, c1 are not Float64 or Int32 variables"


def test_a_refused_fmi3_initialization_names_the_fmus_message():
    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    messages = []
    with Fmu3Instance(FMU3, "p", log=lambda *m: messages.append(m)) as inst:
        with pytest.raises(FmuError) as info:
            inst.initialize({"m2": -1.0})
        assert str(info.value).startswith("p: initialization refused: parameter m2")
        assert str(info.value) == f"p: {messages[-1][3]}" and messages[-1][1] == "error"


def test_fmi2_the_fmu_is_asked_to_log(monkeypatch):
    from fmpy.fmi2 import FMU2Slave

    calls = _spy(monkeypatch, FMU2Slave, "instantiate")
    with FmuInstance(FMU2, "p", log=quiet):
        pass
    assert calls[0][1]["loggingOn"] is True


def test_fmi3_the_fmu_is_asked_to_log_and_cs_promises_no_rollback(monkeypatch):
    from fmpy.fmi3 import FMU3Model, FMU3Slave

    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    cs_calls = _spy(monkeypatch, FMU3Slave, "instantiate")
    me_calls = _spy(monkeypatch, FMU3Model, "instantiate")
    with Fmu3Instance(FMU3, "p", log=quiet) as inst:
        steps = []

        def do_step(component, t, h, no_rollback, *flags):
            steps.append((t, h, no_rollback.value))
            return 0

        inst._do_step = do_step  # the function do_step calls: fmi3DoStep
        assert inst.do_step(0.0, 0.01) is True
        assert steps == [(0.0, 0.01, True)]
    with Fmu3Instance(FMU3, "m", log=quiet, interface="model-exchange") as inst:
        assert type(inst.slave) is FMU3Model and inst.slave.instanceName == "m"
    assert cs_calls[0][1]["loggingOn"] is True and me_calls[0][1]["loggingOn"] is True


def _variant(
    path: Path,
    tmp_path: Path,
    name: str,
    drop: str | None = None,
    add_me: bool = False,
    extra_attribute: str = "",
) -> Path:
    """A copy of the FMU, its model description without the element ``drop``, with a
    ModelExchange element (FMI 2.0) or an attribute of the root element the schema does
    not know; a copy always has new content (a comment), so a new digest."""
    out = tmp_path / name
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                if drop:
                    start = text.index(f"<{drop} ")
                    text = text[:start] + text[text.index("/>", start) + 2 :]
                if add_me:
                    text = text.replace(
                        "<UnitDefinitions>",
                        '<ModelExchange modelIdentifier="FurutaPendulum" />\n  <UnitDefinitions>',
                        1,
                    )
                if extra_attribute:
                    text = text.replace(
                        "<fmiModelDescription ", f"<fmiModelDescription {extra_attribute} ", 1
                    )
                data = text.encode()
            dst.writestr(item, data)
        dst.comment = name.encode()
    return out


def test_fmi3_each_interface_is_taken_from_its_own_element(tmp_path):
    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    cs_only = _variant(FMU3, tmp_path, "cs.fmu", drop="ModelExchange")
    me_only = _variant(FMU3, tmp_path, "me.fmu", drop="CoSimulation")
    with Fmu3Instance(cs_only, "p", log=quiet) as inst:
        inst.initialize({"theta2_0": 0.1})
        assert inst.do_step(0.0, 0.01)
    with pytest.raises(FmuError, match="has no Model Exchange interface"):
        Fmu3Instance(cs_only, "p", log=quiet, interface="model-exchange")
    with Fmu3Instance(me_only, "p", log=quiet, interface="model-exchange") as inst:
        assert inst.interface == "model-exchange"
    with pytest.raises(FmuError, match=f"^{me_only} has no Co-Simulation interface$"):
        Fmu3Instance(me_only, "p", log=quiet)


def test_open_instance_takes_the_version_and_the_required_names(tmp_path):
    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    for path, cls in ((FMU2, FmuInstance), (FMU3, Fmu3Instance)):
        with open_instance(path, "p", log=quiet, required=("theta1",)) as inst:
            assert type(inst) is cls and inst.name == "p"
        with pytest.raises(FmuError, match=f"^{path} lacks the variables zeta$"):
            open_instance(path, "p", log=quiet, required=("theta1", "zeta"))
    old = tmp_path / "v1.fmu"  # the smallest FMI 1.0 model description fmpy reads
    with zipfile.ZipFile(old, "w") as archive:
        archive.writestr(
            "modelDescription.xml",
            (
                '<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="1.0" '
                'modelName="old" modelIdentifier="old" '
                'guid="{00000000-0000-0000-0000-000000000000}" '
                'numberOfContinuousStates="0" numberOfEventIndicators="0"><ModelVariables/>'
                "</fmiModelDescription>\n"
            ),
        )
    assert fmi_version(old) == "1.0"  # a file not read before: its own description
    with pytest.raises(FmuError) as info:
        open_instance(old, "p")
    assert str(info.value) == f"{old}: FMI version 1.0 is not supported (2.0 or 3.0)"


def test_release_deletes_the_extracted_folders_and_tolerates_missing_ones(tmp_path):
    path = _variant(FMU2, tmp_path, "copy.fmu") if FMU2.is_file() else None
    if path is None:
        pytest.skip(f"{FMU2} not built: run 'make fmu'")
    first = FmuInstance(path, "a", log=quiet)
    second = FmuInstance(FMU2, "b", log=quiet)
    folders = [first._unzip_dir, second._unzip_dir]
    first.close()
    second.close()
    assert all(os.path.isdir(f) for f in folders) and folders[0] != folders[1]
    shutil.rmtree(folders[0])  # deleted by someone else meanwhile
    release_extracted()
    assert not any(os.path.exists(f) for f in folders)
    assert fmu_module._EXTRACTED == {}
    with FmuInstance(FMU2, "c", log=quiet) as again:  # extracts anew
        assert os.path.isdir(again._unzip_dir)


def _fmi(instance) -> str:
    return "fmi2" if isinstance(instance, FmuInstance) else "fmi3"


def _stand_in(instance, status, logged=None):
    """A doStep that logs ``logged`` (status, message) through the driver's logger
    callback, as an FMU does inside its call, and returns ``status``."""

    def do_step(component, t, h, *args):
        if logged:
            instance._record(instance.name, logged[0], b"category", logged[1].encode())
        return status

    return do_step


@pytest.mark.parametrize(
    "status,logged,answer",
    [
        (0, None, True),
        (1, (1, "slow"), True),
        (2, None, False),
        (2, (2, "diverged"), False),
        (2, (1, "hm"), False),
        (2, (3, "refused: why"), "p: refused: why"),
        (2, (4, "dead"), "p: dead"),
        (3, None, "p: {fmi}DoStep returned error"),
        (3, (3, "bad"), "p: {fmi}DoStep returned error: bad"),
        (4, None, "p: {fmi}DoStep returned fatal"),
    ],
)
def test_do_step_tells_a_divergence_from_a_refusal(instance, monkeypatch, status, logged, answer):
    """True when done; False for a discard (a divergence); FmuError for a discard behind
    a refusal logged at error or fatal, and for error and fatal."""
    monkeypatch.setattr(instance, "_do_step", _stand_in(instance, status, logged))
    instance.last_status = "error"  # left by an earlier call: not this step's
    if isinstance(answer, bool):
        assert instance.do_step(0.0, 0.01) is answer
        return
    with pytest.raises(FmuError) as info:
        instance.do_step(0.0, 0.01)
    assert str(info.value) == answer.format(fmi=_fmi(instance))


def test_fmi2_do_step_promises_no_rollback(monkeypatch):
    with FmuInstance(FMU2, "p", log=quiet) as inst:
        calls = []
        monkeypatch.setattr(inst, "_do_step", lambda c, t, h, *a: calls.append((t, h, a)) or 0)
        assert inst.do_step(0.5, 0.01) is True
        assert calls == [(0.5, 0.01, (1,))]  # fmi2True, not merely true


@pytest.mark.parametrize("status,label", [(0, "ok"), (5, "pending"), (6, "6"), (-1, "-1")])
def test_the_logger_labels_each_status(instance, status, label):
    messages = []
    instance._log = lambda *m: messages.append(m)
    instance._record("p", status, b"c", b"m")
    assert messages == [("p", label, "c", "m")] and instance.last_status == label


def test_a_refusal_with_an_error_status_raises_the_fmus_message_once(instance, monkeypatch):
    """The loader returns fmi2Error/fmi3Error after a logged refusal: the error is the
    FMU's message, as when the status was OK (pythonfmu alone), not the message twice."""
    from fmpy.fmi1 import FMICallException

    def refuse():
        instance._record("p", 3, b"c", b"the FMU's reason")
        raise FMICallException(function=f"{_fmi(instance)}ExitInitializationMode", status=3)

    monkeypatch.setattr(instance.slave, "exitInitializationMode", refuse)
    with pytest.raises(FmuError) as info:
        instance.initialize({"theta2_0": 0.1})
    assert isinstance(info.value.__cause__, FMICallException)
    assert str(info.value) == "p: the FMU's reason"


def test_a_failed_fmi_call_without_a_logged_error_names_the_call(instance, monkeypatch):
    from fmpy.fmi1 import FMICallException

    def fail():
        instance._record("p", 1, b"c", b"a warning")
        raise FMICallException(function=f"{_fmi(instance)}ExitInitializationMode", status=3)

    monkeypatch.setattr(instance.slave, "exitInitializationMode", fail)
    with pytest.raises(FmuError) as info:
        instance.initialize({"theta2_0": 0.1})
    exc = info.value.__cause__
    assert isinstance(exc, FMICallException)
    assert str(info.value) == f"p: {exc}: a warning"


@pytest.mark.parametrize("level", [3, 4])
def test_a_refusal_logged_during_initialization_is_an_error(instance, monkeypatch, level):
    real = instance.slave.exitInitializationMode

    def exit_logging():
        real()
        instance._record("p", level, b"c", b"no, not these values")

    monkeypatch.setattr(instance.slave, "exitInitializationMode", exit_logging)
    with pytest.raises(FmuError) as info:
        instance.initialize({"theta2_0": 0.1})
    assert str(info.value) == "p: no, not these values"


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_a_failed_instantiation_propagates_and_frees_nothing(version, monkeypatch):
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    cls, path, slave_cls = (
        (FmuInstance, FMU2, FMU2Slave) if version == "fmi2" else (Fmu3Instance, FMU3, FMU3Slave)
    )
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu'")

    def fail(self, *args, **kwargs):
        raise RuntimeError("instantiation failed")

    monkeypatch.setattr(slave_cls, "instantiate", fail)
    freed = _spy(monkeypatch, slave_cls, "freeInstance")
    with pytest.raises(RuntimeError, match="^instantiation failed$"):
        cls(path, "p", log=quiet)
    assert freed == []


def test_close_frees_an_instance_whose_terminate_fails(instance, monkeypatch):
    from fmpy.fmi1 import FMICallException

    instance.initialize({"theta2_0": 0.1})

    def refuse():
        raise FMICallException(function="terminate", status=3)

    monkeypatch.setattr(instance.slave, "terminate", refuse)
    freed = _spy(monkeypatch, instance.slave, "freeInstance")
    instance.close()
    assert len(freed) == 1


def test_fmi2_an_fmu_without_co_simulation_is_refused(tmp_path):
    me_only = _variant(FMU2, tmp_path, "me2.fmu", drop="CoSimulation", add_me=True)
    with pytest.raises(FmuError) as info:
        FmuInstance(me_only, "p", log=quiet)
    assert str(info.value) == f"{me_only} has no Co-Simulation interface"


def test_an_unreadable_fmu_file_is_an_error_naming_why(tmp_path, monkeypatch):
    path = tmp_path / "locked.fmu"
    shutil.copy(FMU2, path)

    def locked(self):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_bytes", locked)
    with pytest.raises(FmuError) as info:
        FmuInstance(path, "p", log=quiet)
    assert str(info.value) == f"cannot read {path}: Permission denied"

    def odd(self):
        raise OSError("no reason given")

    monkeypatch.setattr(Path, "read_bytes", odd)
    with pytest.raises(FmuError) as info:
        fmi_version(path)
    assert str(info.value) == f"cannot read {path}: no reason given"


def test_instances_of_one_fmu_share_its_description_and_folder(tmp_path, monkeypatch):
    """Read and extracted once per process (README); the folders are deleted at exit."""
    registered = []
    monkeypatch.setattr(fmu_module.atexit, "register", registered.append)
    # As at the start of a process (a test process may have read this very content).
    monkeypatch.setattr(fmu_module, "_DESCRIPTIONS", {})
    release_extracted()
    copy = _variant(FMU2, tmp_path, "shared.fmu")
    with FmuInstance(copy, "a", log=quiet) as a:
        assert registered == [release_extracted]  # with the first folder
        with FmuInstance(copy, "b", log=quiet) as b, FmuInstance(FMU2, "c", log=quiet) as c:
            assert a.model_description is b.model_description
            assert a._unzip_dir == b._unzip_dir != c._unzip_dir
    assert registered == [release_extracted]  # and once only
    release_extracted()


def test_an_fmu_outside_the_schema_is_read_as_far_as_it_goes(tmp_path, monkeypatch):
    """The driver does not validate (``fmpy validate`` does): an attribute the schema
    does not know does not keep it from running the FMU."""
    from fmpy import read_model_description
    from fmpy.model_description import ValidationError

    monkeypatch.setattr(fmu_module, "_DESCRIPTIONS", {})  # not read by an earlier test
    odd = _variant(FMU2, tmp_path, "odd.fmu", extra_attribute='vendorFlag="1"')
    with pytest.raises(ValidationError, match="vendorFlag"):
        read_model_description(str(odd), validate=True)  # truly outside the schema
    with FmuInstance(odd, "p", log=quiet) as inst:
        inst.initialize({"theta2_0": 0.1})
        assert inst.do_step(0.0, 0.01)


def test_a_refused_step_is_reported_once_not_again_by_the_next_call(instance, monkeypatch):
    """The FMI 3.0 driver raises on a refusal remembered from the FMU's log: after
    do_step has raised it, the next get must not raise it a second time."""
    monkeypatch.setattr(instance, "_do_step", _stand_in(instance, 2, (3, "refused: why")))
    with pytest.raises(FmuError, match="^p: refused: why$"):
        instance.do_step(0.0, 0.01)
    assert instance.port(["theta1"]).get() == (0.0,)


# -- the project's plant FMUs through the drivers -------------------------------------------

X0 = PendulumState(0.0, 0.2, 0.1, -0.3)


def collect():
    messages = []
    return messages, (
        lambda instance, status, category, msg: messages.append((instance, status, category, msg))
    )


def _bad(name, value):
    params = PendulumParameters()
    object.__setattr__(params, name, value)  # past the dataclass's own check
    return params


@pytest.mark.parametrize("name,value", [("m2", -1.0), ("c1", -0.5), ("g", math.nan)])
def test_a_refused_initialization_is_an_error_naming_it(fmu, name, value):
    messages, log = collect()
    with FmuPlant(fmu, log=log) as plant:
        with pytest.raises(FmuError, match=name):
            plant.initialize(_bad(name, value), X0)
        assert any(m[1] == "error" and name in m[3] for m in messages), messages
        with pytest.raises(FmuError, match="refused"):
            plant.do_step(0.0, 0.01, 0.0)
        # reset clears the refusal: a valid initialization runs as a fresh instance.
        plant.reset()
        plant.initialize(PendulumParameters(), X0)
        assert plant.outputs() == tuple(X0)
        assert plant.do_step(0.0, 0.01, 0.01)
        assert plant.outputs() == tuple(advance(X0, 0.01, PendulumParameters(), 0.01))


@pytest.mark.parametrize(
    "t,h,tau,needle",
    [
        (0.5, 0.01, 0.0, "currentCommunicationPoint"),
        (0.01, 0.0, 0.0, "step size"),
        (0.01, 6000.0, 0.0, "step size"),
        (0.01, 0.01, math.nan, "tau"),
    ],
)
def test_a_refused_step_is_an_error_naming_it(fmu, t, h, tau, needle):
    """After one step (the FMI 3.0 plant takes its time from its first step, README)."""
    messages, log = collect()
    with FmuPlant(fmu, log=log) as plant:
        plant.initialize(PendulumParameters(), X0)
        assert plant.do_step(0.0, 0.01, 0.0)
        assert plant.outputs() == tuple(advance(X0, 0.0, PendulumParameters(), 0.01))
        with pytest.raises(FmuError, match=needle) as info:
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
    with pytest.raises(FmuError, match="FMU not found"):
        FmuPlant(tmp_path / "none.fmu")
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(FmuError, match="cannot read"):
        FmuPlant(bad)
    controller = ROOT / "build" / "SmcAnnController.fmu"
    with pytest.raises(FmuError, match="lacks the variables"):
        FmuPlant(controller)


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_each_driver_names_what_is_wrong_with_the_fmu(version, plant_fmu, tmp_path):
    """The FMI 2.0 and 3.0 instance classes, opened directly."""
    from cosim.fmu import Fmu3Instance, FmuError, FmuInstance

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
    from cosim.fmu import Fmu3Instance, FmuError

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
            inst._callbacks.componentEnvironment, b"inst \xff", status, category, message
        )
        instance = "inst \ufffd"
    else:
        inst = Fmu3Instance(FMU3, "p", log=log)
        callback = lambda status, category, message: inst._logger(  # noqa: E731
            None, status, category, message
        )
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
        except FmuError as exc:
            result = ("FmuError", exc)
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
    at status error is an FmuError naming the problem."""
    from cosim.plant import PythonPlant

    runs = {}
    for backend, make in (
        ("fmu", lambda log: FmuPlant(plant_fmu, log=log)),
        ("python", lambda log: PythonPlant(log=log)),
    ):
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
    assert python_error[0] == "FmuError" and str(python_error[1]) == text
    assert fmu_calls[3][1][0][1:3] == ("discard", "logStatusDiscard")
    assert python_calls[4][0][0] == "FmuError"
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
            a.do_step(0.0, 0.01)  # c is closed: a's messages still reach a
        assert len(got["a"]) == 2 and got["a"][-1][1] == "error"


def test_fmi2_messages_reach_the_logger_from_the_first_instance_and_none_is_kept_after_close(
    plant_fmu,
):
    """The dispatcher of FMI 2.0 messages (see the test above) is made with the first
    instance of a process and forgets an instance when it is closed; a message for an
    instance that is gone is dropped, never raised into the FMU's call."""
    import cosim.fmu.fmi2 as fmu_module  # the FMI 2.0 dispatcher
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


@pytest.mark.parametrize(
    "path, driver",
    [
        (ROOT / "build" / "native" / "fmi3" / "SmcAnnController.fmu", "fmi3"),
        (ROOT / "build" / "native" / "SmcAnnController.fmu", "fmi2"),
    ],
    ids=["fmi3 Int32", "fmi2 Integer"],
)
def test_integer_start_values_reach_the_fmu(path, driver):
    """The controller's ``variant`` is an Integer (FMI 2.0) or Int32 (FMI 3.0) parameter:
    set at initialization it selects the law. Oracle: the controllers' own rule, the RBF
    term d_hat is zero for smc-sat (1) and not for smc-ann (2) once s is off zero."""
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu'")
    cls = Fmu3Instance if driver == "fmi3" else FmuInstance
    d_hat = {}
    for variant in (1, 2):
        with cls(path, "c", log=quiet) as inst:
            inst.initialize({"variant": variant})
            port = inst.port(["theta1", "theta2", "omega1", "omega2"])
            out = inst.port(["tau", "d_hat"])
            port.set([0.0, 0.2, 0.0, 0.0])
            for k in range(3):
                assert inst.do_step(k * 0.01, 0.01)
            d_hat[variant] = out.get()[1]
    assert d_hat[1] == 0.0 and d_hat[2] != 0.0, d_hat


def test_the_plant_fmu_is_the_one_given_or_the_default_or_an_error_naming_where(
    monkeypatch, tmp_path
):
    import cosim.data
    from cosim.plant import DEFAULT_PLANT, FmuNotBuiltError, plant_fmu

    given = tmp_path / "mine.fmu"
    with pytest.raises(FmuNotBuiltError) as info:
        plant_fmu(given)
    assert str(info.value) == (
        f"plant FMU not found: {given} (pass the path of a built FurutaPendulum.fmu)"
    )
    given.write_bytes(b"PK")
    assert plant_fmu(str(given)) == given
    first, second = tmp_path / "a", tmp_path / "b"
    monkeypatch.setattr(cosim.data, "ROOTS", (first, second))
    with pytest.raises(FmuNotBuiltError) as info:
        plant_fmu()
    assert str(info.value) == (
        f"plant FMU not found: {DEFAULT_PLANT} in {first} or {second} "
        f"(run 'make fmu' in the project folder)"
    )
    (second / DEFAULT_PLANT).parent.mkdir(parents=True)
    (second / DEFAULT_PLANT).write_bytes(b"PK")
    assert plant_fmu() == second / DEFAULT_PLANT


def test_a_ports_values_at_share_its_array_from_the_offset(instance):
    port = instance.port(["theta1", "theta2", "omega1", "omega2"])
    port.values[:] = [1.0, 2.0, 3.0, 4.0]
    view = port.values_at(1, 2)
    assert list(view) == [2.0, 3.0]
    view[1] = 7.5  # the same memory: no copy either way
    assert list(port.values) == [1.0, 2.0, 7.5, 4.0]
    assert len(port.values_at(4, 0)) == 0 and list(port.values_at(0, 4)) == [1.0, 2.0, 7.5, 4.0]
    for start, n in ((3, 2), (-1, 1), (0, 5)):
        with pytest.raises(ValueError) as info:
            port.values_at(start, n)
        assert str(info.value) == f"values {start}..{start + n} of 4"


def test_open_plant_names_what_it_does_not_know_and_what_does_not_go_together(plant_fmu):
    from cosim.plant import FmuPlant, PlantSettingError, PythonPlant, open_plant

    cases = [
        ({"backend": "fmi"}, "unknown backend 'fmi'; known: fmu, python"),
        ({"interface": "me"}, "unknown interface 'me'; known: co-simulation, model-exchange"),
        ({"rtol": 1e-6}, "rtol applies to the model-exchange interface only"),
        (
            {"backend": "python", "interface": "model-exchange"},
            "the model-exchange interface needs the fmu backend",
        ),
    ]
    for settings, message in cases:
        with pytest.raises(PlantSettingError) as info:
            open_plant(fmu=plant_fmu, **settings)
        assert str(info.value) == message
    with open_plant(fmu=plant_fmu) as plant:  # the defaults: the FMU, Co-Simulation
        assert isinstance(plant, FmuPlant) and plant._fmu.name == "plant"
    python = open_plant("python", instance_name="p2")
    assert isinstance(python, PythonPlant) and python._name == "p2"
    python.close()
    native = ROOT / "build" / "native" / "FurutaPendulum.fmu"
    with open_plant(fmu=native, interface="model-exchange", rtol=1e-6) as me:
        assert me.relative_tolerance == 1e-6 and me._fmu.name == "plant"


def test_a_port_given_values_of_another_length_is_refused(instance):
    import ctypes

    with pytest.raises(ValueError) as info:
        instance.port(["theta1", "theta2"], values=(ctypes.c_double * 3)())
    assert str(info.value) == "3 values for 2 variables"


def test_the_plant_drivers_failing_set_of_the_torque_is_an_error_naming_the_call(
    plant_fmu, monkeypatch
):
    """The FMUs never refuse a finite torque: a set answering fmi2Error is made here."""
    from cosim.fmu import common
    from cosim.plant import open_plant

    original = common.RealPort.raw_set

    def failing_raw_set(port):
        _, inst, what = original(port)
        return (lambda: 3), inst, what

    monkeypatch.setattr(common.RealPort, "raw_set", failing_raw_set)
    with open_plant(fmu=plant_fmu) as plant:
        plant.initialize(PendulumParameters(), PendulumState(0.0, 0.1, 0.0, 0.0))
        with pytest.raises(FmuError) as info:
            plant.do_step(0.0, 0.01, 0.0)
        assert str(info.value) == "plant: fmi2SetReal returned error"


def test_open_plant_names_its_instance_and_takes_the_fmu_given(plant_fmu, tmp_path):
    from cosim.plant import FmuNotBuiltError, open_plant

    with open_plant(fmu=plant_fmu, instance_name="p7") as plant:
        assert plant._fmu.name == "p7"
    native = ROOT / "build" / "native" / "FurutaPendulum.fmu"
    with open_plant(fmu=native, interface="model-exchange", instance_name="m7") as me:
        assert me._fmu.name == "m7"
    with pytest.raises(FmuNotBuiltError):
        open_plant(fmu=tmp_path / "nowhere.fmu")
