"""Each slave class run in this process answers every FMI call exactly like its built FMU.

The same sequence of calls (set-up, parameters, initialization, inputs,
outputs, steps, refusals, FMU-state rollback) goes to the slave class
imported from the working tree, called as pythonfmu's binary calls it, and
to the FMU through fmpy (raw calls, fmpy's FMU2Slave); after every call the
results, the statuses and the messages to the logger must be the same, bit
for bit.

What this checks, and what not: ``make test`` builds the FMUs from the same
working tree, so both sides run the same slave and model code, and this is no
oracle of what that code does (the model's, the framework's and the
controller's own tests are).  It checks the way from the code to the FMU: the
FMU's embedded, renamed copy of the slave and the model (README, "Every FMU
runs its own code"), pythonfmu's binary and the FMU's native loader (which
makes a refusal logged at status error the call's status) answer every call
as the code answers it in process, and :class:`InProcess` is true to how
pythonfmu's binary calls a slave.  Under ``make mutate`` the FMUs, built
before, keep the unmutated code while the slave here runs a mutant; there,
and only there, the FMU is an oracle of the unmutated sources.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from furuta_model import PendulumParameters, parameter_info

from controllers import ControllerGains, SlidingModeController

ROOT = Path(__file__).resolve().parents[2]
CONTROLLER_FMU = ROOT / "build" / "SmcAnnController.fmu"
_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


class InProcess:
    """The slave class, called as pythonfmu's binary calls it."""

    def __init__(self, slave_class):
        self.s = slave_class(instance_name="x", resources=None)
        self.s.log_queue.clear()
        self.vr = {v.name: vr for vr, v in self.s.vars.items()}
        self.types = {v.name: type(v).__name__ for v in self.s.vars.values()}
        self.states = []

    def messages(self):
        out = [(m.status.name, m.msg) for m in self.s.log_queue]
        self.s.log_queue.clear()
        return out

    def call(self, op, *args):
        """The answer of one call as the FMU gives it: its native loader turns a
        refusal the slave logged at status error into the call's status (pythonfmu
        returns OK, or discard for a refused step)."""
        before = len(self.s.log_queue)
        answer = self._pythonfmu_call(op, *args)
        logged = {m.status.name for m in self.s.log_queue[before:]}
        worst = "fatal" if "fatal" in logged else "error" if "error" in logged else None
        return worst or answer

    def _pythonfmu_call(self, op, *args):
        s = self.s
        if op == "setup":
            s.setup_experiment(args[0], None, None)
        elif op == "enter":
            s.enter_initialization_mode()
        elif op == "exit":
            s.exit_initialization_mode()
        elif op == "set":
            for name, value in args[0].items():
                if self.types[name] == "Integer":
                    s.set_integer([self.vr[name]], [int(value)])
                else:
                    s.set_real([self.vr[name]], [float(value)])
        elif op == "get":
            return tuple(s.get_real([self.vr[n] for n in args[0]]))
        elif op == "step":
            return "ok" if s.do_step(*args) else "discard"
        elif op == "save":
            self.states.append(s._get_fmu_state())
        elif op == "restore":
            s._set_fmu_state(self.states[args[0]])
        return None

    def close(self):
        self.s.terminate()


class ViaFmpy:
    """The FMU through fmpy's FMU2Slave, with a logger that keeps the messages."""

    def __init__(self, fmu_path):
        from cosim.fmu import FmuInstance

        self._log = []
        self._instance = FmuInstance(
            fmu_path, "x", log=lambda i, status, c, msg: self._log.append((status, msg))
        )
        self.slave = self._instance.slave
        self.vr = self._instance.vr
        self.types = self._instance.types
        self.states = []

    def messages(self):
        out, self._log[:] = list(self._log), []
        return out

    def call(self, op, *args):
        from fmpy.fmi1 import FMICallException

        s = self.slave
        try:
            if op == "setup":
                s.setupExperiment(startTime=args[0])
            elif op == "enter":
                s.enterInitializationMode()
            elif op == "exit":
                s.exitInitializationMode()
            elif op == "set":
                for name, value in args[0].items():
                    if self.types[name] == "Integer":
                        s.setInteger([self.vr[name]], [int(value)])
                    else:
                        s.setReal([self.vr[name]], [float(value)])
            elif op == "get":
                return tuple(s.getReal([self.vr[n] for n in args[0]]))
            elif op == "step":
                s.doStep(*args)
                return "ok"
            elif op == "save":
                self.states.append(s.getFMUState())
            elif op == "restore":
                s.setFMUState(self.states[args[0]])
        except FMICallException as exc:
            return _STATUS[exc.status]
        return None

    def close(self):
        for state in self.states:
            self.slave.freeFMUState(state)
        self._instance.close()


def same_answers(slave_class, fmu_path, calls):
    """Run ``calls`` on both; assert equal results and messages after every call."""
    a, b = InProcess(slave_class), ViaFmpy(fmu_path)
    try:
        for i, (op, *args) in enumerate(calls):
            got, want = a.call(op, *args), b.call(op, *args)
            if op == "get" and not isinstance(want, str):  # a str: the refused get's status
                # Bit for bit, NaN included.
                assert np.array_equal(np.array(got), np.array(want), equal_nan=True), (
                    i,
                    op,
                    args,
                    got,
                    want,
                )
            else:
                assert got == want, (i, op, args, got, want)
            assert a.messages() == b.messages(), (i, op, args)
    finally:
        a.close()
        b.close()


# -- the plant -------------------------------------------------------------------------

PLANT_OUT = ["theta1", "theta2", "omega1", "omega2"]


def plant_init(**values):
    return [
        ("setup", 0.0),
        ("enter",),
        ("set", values),
        ("get", PLANT_OUT),
        ("exit",),
        ("get", PLANT_OUT),
    ]


def _plant_class():
    from fmu_src.packaging.models import load_slave

    return load_slave("FurutaPendulum", 2)


def _steps(t0, taus, h=0.01):
    calls = []
    for k, tau in enumerate(taus):
        calls += [("set", {"tau": tau}), ("step", t0 + k * h, h), ("get", PLANT_OUT)]
    return calls


def test_plant_steps_states_and_rollback(plant_fmu):
    taus = np.random.default_rng(20261215).uniform(-0.05, 0.05, 40)
    calls = plant_init(theta2_0=0.3, omega1_0=-0.2, c1=0.004, m2=0.5)
    calls += _steps(0.0, taus[:20]) + [("save",)] + _steps(0.2, taus[20:])
    calls += [("restore", 0), ("get", PLANT_OUT)] + _steps(0.2, taus[20:])
    same_answers(_plant_class(), plant_fmu, calls)


@pytest.mark.parametrize(
    "name,value",
    [
        ("m2", -1.0),
        ("l1", 0.0),
        ("l2", math.inf),
        ("I1", -0.1),
        ("I2", math.nan),
        ("g", 0.0),
        ("c1", -0.001),
        ("c2", math.nan),
        ("theta2_0", math.inf),
        ("omega1_0", math.nan),
    ],
)
def test_plant_refuses_invalid_start_values_like_the_fmu(plant_fmu, name, value):
    same_answers(_plant_class(), plant_fmu, plant_init(**{name: value}) + _steps(0.0, [0.0, 0.0]))


@pytest.mark.parametrize(
    "t,h,tau",
    [
        (0.0, 0.0, 0.0),
        (0.0, -0.01, 0.0),
        (0.0, math.nan, 0.0),
        (0.0, 6000.0, 0.0),
        (0.0, 5000.0, 0.0),
        (0.5, 0.01, 0.0),
        (0.0, 0.01, math.inf),
        (0.0, 0.01, 1e300),
        (1e-13, 0.01, 0.0),
    ],
)
def test_plant_refuses_or_discards_steps_like_the_fmu(plant_fmu, t, h, tau):
    calls = (
        plant_init(theta2_0=0.2)
        + [("set", {"tau": tau}), ("step", t, h), ("get", PLANT_OUT)]
        + _steps(0.0, [0.01, 0.02])
    )
    same_answers(_plant_class(), plant_fmu, calls)


def test_plant_step_before_initialization_like_the_fmu(plant_fmu):
    calls = [("setup", 0.0), ("set", {"tau": 0.0}), ("step", 0.0, 0.01), ("get", PLANT_OUT)]
    same_answers(_plant_class(), plant_fmu, calls)


def test_plant_refused_initialization_stays_refused_after_a_rollback(plant_fmu):
    calls = plant_init(m2=-1.0) + [("save",)] + _steps(0.0, [0.0]) + [("restore", 0)]
    calls += _steps(0.0, [0.0])
    same_answers(_plant_class(), plant_fmu, calls)


# -- the controller ----------------------------------------------------------------------

CTRL_OUT = ["tau", "s", "d_hat", "kappa"]
STATE_IN = ["theta1", "theta2", "omega1", "omega2"]


@pytest.fixture(scope="module")
def controller_fmu():
    if not CONTROLLER_FMU.is_file():
        pytest.skip(f"{CONTROLLER_FMU} not built: run 'make fmu'")
    return CONTROLLER_FMU


def _controller_class():
    from fmu_src.packaging.models import load_slave

    return load_slave("SmcAnnController", 2)


def ctrl_init(**values):
    return [("setup", 0.0), ("enter",), ("set", values), ("exit",)]


def _states(n):
    """Measured states along a smooth made-up trajectory (the inputs need no plant)."""
    t = np.arange(n) * 0.01
    return [
        dict(
            zip(
                STATE_IN,
                (
                    0.1 * np.sin(t[k]),
                    0.2 * np.cos(3 * t[k]),
                    0.1 * np.cos(t[k]),
                    -0.6 * np.sin(3 * t[k]),
                ),
            )
        )
        for k in range(n)
    ]


def _ctrl_steps(states, t0=0.0, h=0.01):
    calls = []
    for k, x in enumerate(states):
        calls += [("set", x), ("get", CTRL_OUT), ("step", t0 + k * h, h), ("get", CTRL_OUT)]
    return calls


@pytest.mark.parametrize("variant", [0, 1, 2])
def test_controller_outputs_steps_and_rollback(controller_fmu, variant):
    states = _states(30)
    calls = ctrl_init(variant=variant, theta1_ref=0.05, eta=150.0, phi=0.3, psi=0.5)
    calls += _ctrl_steps(states[:15]) + [("save",)] + _ctrl_steps(states[15:], t0=0.15)
    calls += [("restore", 0), ("get", CTRL_OUT)] + _ctrl_steps(states[15:], t0=0.15)
    # The same inputs set again after a step: the outputs are recomputed (new weights).
    calls += [("set", states[-1]), ("get", CTRL_OUT)]
    same_answers(_controller_class(), controller_fmu, calls)


@pytest.mark.parametrize(
    "values",
    [
        {"phi": 0.0},
        {"psi": -1.0},
        {"eta": -1.0},
        {"alpha_a": 0.0},
        {"zeta": math.nan},
        {"variant": 3},
        {"variant": -1},
        {"m2_hat": -1.0},
        {"l2_hat": 0.0},
        {"g_hat": math.inf},
        {"sample_period": 0.0},
        {"theta1_ref": math.nan},
    ],
)
def test_controller_refuses_invalid_parameters_like_the_fmu(controller_fmu, values):
    calls = ctrl_init(**values) + _ctrl_steps(_states(2))
    same_answers(_controller_class(), controller_fmu, calls)


@pytest.mark.parametrize(
    "t,h",
    [(0.0, 0.02), (0.0, 0.01 * (1 + 2e-9)), (0.0, 0.01 * (1 + 5e-10)), (0.3, 0.01), (0.0, 0.0)],
)
def test_controller_refuses_steps_like_the_fmu(controller_fmu, t, h):
    x = _states(1)[0]
    calls = ctrl_init() + [("set", x), ("get", CTRL_OUT), ("step", t, h), ("get", CTRL_OUT)]
    calls += _ctrl_steps(_states(2), t0=0.0)
    same_answers(_controller_class(), controller_fmu, calls)


@pytest.mark.parametrize("name", STATE_IN)
def test_controller_refuses_a_non_finite_input_like_the_fmu(controller_fmu, name):
    x = {**_states(1)[0], name: math.nan}
    calls = ctrl_init() + [("set", x), ("get", CTRL_OUT), ("step", 0.0, 0.01)]
    calls += _ctrl_steps(_states(2))
    same_answers(_controller_class(), controller_fmu, calls)


def test_controller_refuses_a_zero_input_gain_like_the_fmu(controller_fmu):
    """M_s = 0 at the measured state: an error message, NaN outputs, the step refused."""
    hat = {n: parameter_info(n)["default"] * 1.15 for n in ("m2", "l1", "l2", "I1", "I2")}
    model = PendulumParameters().with_values(c1=0.0, c2=0.0, **hat)
    x = (0.0, 0.01, 0.0, 0.0)
    p = model
    guess = 0.1 * (p.I2 + p.m2 * p.l2**2) / (p.m2 * p.l1 * p.l2 * math.cos(x[1]))
    candidates = [guess]
    for _ in range(4):
        candidates += [
            math.nextafter(candidates[-2 if len(candidates) > 1 else 0], 0.0),
            math.nextafter(candidates[-1], 1.0),
        ]
    alpha_u = next(
        (
            a
            for a in candidates
            if SlidingModeController(model, ControllerGains(alpha_u=a, lambda_u=3.0)).sliding_model(
                x
            )[0]
            == 0.0
        ),
        None,
    )
    assert alpha_u is not None, "no alpha_u gives M_s = 0.0 exactly"
    calls = ctrl_init(alpha_u=alpha_u) + [
        ("set", dict(zip(STATE_IN, x))),
        ("get", CTRL_OUT),
        ("step", 0.0, 0.01),
    ]
    same_answers(_controller_class(), controller_fmu, calls)


def test_controller_step_before_initialization_like_the_fmu(controller_fmu):
    calls = [("setup", 0.0), ("set", _states(1)[0]), ("get", CTRL_OUT), ("step", 0.0, 0.01)]
    same_answers(_controller_class(), controller_fmu, calls)


# -- the variables -------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["plant", "controller"])
def test_the_slave_declares_the_variables_of_its_built_fmu(which, plant_fmu, controller_fmu):
    """Name, value reference, causality, variability, initial, start, unit and description
    of every variable: the working tree's slave (its model package's and gains' metadata)
    and the modelDescription of the built FMU agree."""
    from fmpy import read_model_description

    slave_class, fmu = (
        (_plant_class(), plant_fmu) if which == "plant" else (_controller_class(), controller_fmu)
    )
    slave = slave_class(instance_name="x", resources=None)
    declared = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
    # the initial attribute as written (fmpy fills in FMI's defaults): the build lists
    # the outputs whose initial says calculated in <InitialUnknowns>
    with zipfile.ZipFile(fmu) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    written_initial = {sv.get("name"): sv.get("initial") for sv in root.iter("ScalarVariable")}
    mine = {v.name: v for v in slave.vars.values()}
    assert sorted(mine) == sorted(declared)
    for name, v in mine.items():
        d = declared[name]
        assert getattr(v.initial, "name", None) == written_initial[name], name
        assert v.value_reference == d.valueReference, name
        assert v.causality.name == d.causality, name
        assert v.variability.name == d.variability, name
        assert v.description == d.description, name
        assert slave.TABLE.units.get(name) == d.unit, name
        if d.start is not None:
            # pythonfmu writes "%.16g", one digit short of a round trip; the build
            # rewrites every start with repr (l1_hat = 0.057499999999999996 exactly).
            assert float(v.getter()) == float(d.start), name


# -- rollbacks that carry a refusal or pending outputs --------------------------------------


def test_plant_rollback_to_before_initialization_refuses_steps_again(plant_fmu):
    calls = [("setup", 0.0), ("save",), ("enter",), ("set", {"theta2_0": 0.1}), ("exit",)]
    calls += _steps(0.0, [0.01, 0.0]) + [("restore", 0), ("get", PLANT_OUT)]
    calls += _steps(0.0, [0.01])
    same_answers(_plant_class(), plant_fmu, calls)


def test_controller_rollback_to_before_initialization_refuses_steps_again(controller_fmu):
    calls = [("setup", 0.0), ("save",)] + ctrl_init()[1:] + _ctrl_steps(_states(3))
    calls += [("restore", 0), ("get", CTRL_OUT), ("step", 0.0, 0.01)]
    same_answers(_controller_class(), controller_fmu, calls)


@pytest.mark.parametrize("variant", [0, 2])
def test_controller_rollback_keeps_the_pending_outputs(controller_fmu, variant):
    """Saved between reading the outputs at t_k and the step: restored, the outputs
    (not recomputed) and the step from t_k are those of the first pass."""
    states = _states(8)
    calls = ctrl_init(variant=variant) + _ctrl_steps(states[:4])
    calls += [("set", states[4]), ("get", CTRL_OUT), ("save",), ("step", 0.04, 0.01)]
    calls += _ctrl_steps(states[5:], t0=0.05)
    calls += [("restore", 0), ("get", CTRL_OUT), ("step", 0.04, 0.01), ("get", CTRL_OUT)]
    calls += _ctrl_steps(states[5:], t0=0.05)
    # Saved right after a step (outputs held), restored after more steps.
    calls += [("save",)] + _ctrl_steps(states[:3], t0=0.08) + [("restore", 1), ("get", CTRL_OUT)]
    same_answers(_controller_class(), controller_fmu, calls)


def test_controller_rollback_of_a_refused_initialization_stays_refused(controller_fmu):
    calls = ctrl_init(phi=0.0) + [("save",)] + _ctrl_steps(_states(1))
    calls += [("restore", 0)] + _ctrl_steps(_states(2))
    same_answers(_controller_class(), controller_fmu, calls)


def test_controller_outputs_right_after_initialization(controller_fmu):
    """No input set yet: the outputs at the inputs' start values (the upright state)."""
    calls = ctrl_init(theta1_ref=0.1) + [("get", CTRL_OUT), ("step", 0.0, 0.01), ("get", CTRL_OUT)]
    same_answers(_controller_class(), controller_fmu, calls)


def test_controller_rollback_after_a_refused_set_of_a_fixed_parameter(controller_fmu):
    """FMI forbids setting a fixed parameter after initialization: the set is refused (an
    error message, the gain in force unchanged), so a state saved after it restores the
    controller as it ran, and the steps after the rollback repeat those before it."""
    calls = ctrl_init() + _ctrl_steps(_states(2))
    calls += [("set", {"phi": 0.0}), ("save",)] + _ctrl_steps(_states(3)[2:], t0=0.02)
    calls += [("restore", 0), ("get", CTRL_OUT)] + _ctrl_steps(_states(3)[2:], t0=0.02)
    same_answers(_controller_class(), controller_fmu, calls)
    a = InProcess(_controller_class())
    answers = []
    for op, *args in calls:
        answers.append(a.call(op, *args))
        if op == "set" and "phi" in args[0]:
            assert answers[-1] == "error"
            assert a.messages() == [
                (
                    "error",
                    "fmi2SetReal refused: phi is a fixed parameter: "
                    "it can be set before initialization ends; "
                    "nothing set",
                )
            ]
    a.close()
    after_save = calls.index(("save",)) + 1
    after_restore = calls.index(("restore", 0)) + 2
    assert answers[after_save : after_save + 4] == answers[after_restore : after_restore + 4]


@pytest.mark.parametrize("which", ["plant", "controller"])
def test_without_setup_experiment_the_clock_starts_at_zero(which, plant_fmu, controller_fmu):
    """A master that skips fmi2SetupExperiment (FMI 2.0 asks for it) steps from t = 0."""
    if which == "plant":
        calls = plant_init(theta2_0=0.1)[1:] + _steps(0.0, [0.01, 0.0])
        same_answers(_plant_class(), plant_fmu, calls)
    else:
        calls = ctrl_init()[1:] + _ctrl_steps(_states(2))
        same_answers(_controller_class(), controller_fmu, calls)


def test_controller_state_without_its_extra_entries_restores_without_raising():
    """No method of the slave raises (pythonfmu 0.7 corrupts its host after an
    exception): a state holding only the variables, the time and the lifecycle restores
    them."""
    a = InProcess(_controller_class())
    try:
        for op, *args in ctrl_init() + _ctrl_steps(_states(3)):
            a.call(op, *args)
        full = a.s._get_fmu_state()
        a.s._set_fmu_state({k: v for k, v in full.items() if k != "_model"})
        assert a.messages() == []
        # no weights stored: those of a new controller (zero), at the restored inputs
        fresh = InProcess(_controller_class())
        for op, *args in ctrl_init() + [("set", _states(3)[-1])]:
            fresh.call(op, *args)
        assert a.call("get", CTRL_OUT) == fresh.call("get", CTRL_OUT)
        fresh.close()
        assert a.call("step", 0.03, 0.01) == "ok"
    finally:
        a.close()


def test_an_empty_access_of_each_type_is_taken_silently():
    """nvr = 0 is a valid call of every fmi2Get*/fmi2Set*: the slave answers it (pythonfmu's
    own access, with no value) and logs nothing, whatever types it has variables of."""
    s = _plant_class()(instance_name="x", resources=None)
    for get in (s.get_real, s.get_integer, s.get_boolean, s.get_string):
        assert get([]) == []
    for set_ in (s.set_real, s.set_integer, s.set_boolean, s.set_string):
        set_([], [])
    assert list(s.log_queue) == []


def test_the_applied_torque_before_initialization_uses_the_values_set_so_far():
    """tau_applied (furuta_model.applied_torque of tau and the parameters) is an output a
    master may read before initialization ends: with the parameters set so far, NaN while
    one is invalid, and after initialization with those in force."""
    s = _plant_class()(instance_name="x", resources=None)
    vr = {v.name: r for r, v in s.vars.items()}
    s.set_real([vr["tau_max"], vr["tau"]], [0.3, 1.0])
    assert s.get_real([vr["tau_applied"]]) == [0.3]
    s.set_real([vr["tau"]], [-0.2])
    assert s.get_real([vr["tau_applied"]]) == [-0.2]
    s.set_real([vr["m2"]], [-1.0])
    assert math.isnan(s.get_real([vr["tau_applied"]])[0])
    s.set_real([vr["m2"]], [0.5])
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    s.set_real([vr["tau"]], [2.0])
    assert s.get_real([vr["tau_applied"]]) == [0.3]
    assert list(s.log_queue) == []


def test_the_core_state_restores_what_it_holds_and_keeps_what_it_lacks():
    from furuta_fmi.lifecycle import Lifecycle

    s = _plant_class()(instance_name="x", resources=None)
    saved = s.core_state()
    assert s.restore_core_state({"other": 1}) == {"other": 1}  # lacks both: kept
    assert s.lifecycle is Lifecycle.INSTANTIATED and s.refusal == ""
    rest = s.restore_core_state({**saved, "_lifecycle": "REFUSED", "_refusal": "why", "x": 2})
    assert s.lifecycle is Lifecycle.REFUSED and s.refusal == "why" and rest["x"] == 2
    s.restore_core_state({"x": 3})
    assert s.lifecycle is Lifecycle.REFUSED and s.refusal == "why"


def test_a_set_names_the_first_reference_it_cannot_take():
    """Before initialization a parameter may be set: a set of a parameter and an output is
    refused for the output, with its causality."""
    s = _plant_class()(instance_name="x", resources=None)
    vr = {v.name: r for r, v in s.vars.items()}
    s.set_real([vr["m2"], vr["theta2"]], [0.5, 0.1])
    assert [m.msg for m in s.log_queue] == [
        "fmi2SetReal refused: theta2 (output) cannot be set; nothing set"
    ]


def test_the_default_experiment_is_the_tables():
    s = _plant_class()(instance_name="x", resources=None)
    start, stop, step = s.TABLE.default_experiment
    d = s.default_experiment
    assert (d.start_time, d.stop_time, d.step_size) == (start, stop, step)


def test_after_terminate_no_step_is_taken_and_a_set_is_answered():
    s = _plant_class()(instance_name="x", resources=None)
    vr = {v.name: r for r, v in s.vars.items()}
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    s.terminate()
    assert s.do_step(0.0, 0.01) is False
    assert s.log_queue[-1].msg == "doStep refused: terminated"
    s.set_real([vr["tau"]], [0.1])  # an input: answered, no raise
    assert s.get_real([vr["theta2"]]) == [s.theta2]
