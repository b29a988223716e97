"""The FMI 3.0 plant slave run in this process answers every FMI call exactly like its built FMU.

The same sequence of calls goes to the slave class imported from the working
tree (``furuta_pendulum_fmi3_slave.FurutaPendulum``), called as pythonfmu3
0.3.4's C++ layer calls it, and to ``build/fmi3/FurutaPendulum.fmu`` through
:class:`cosim.fmu.Fmu3Instance` (fmpy's FMU3Slave or FMU3Model, raw calls);
after every call the statuses, the values and the messages to the logger
(status, category, text) must be the same, bit for bit (NaN and the sign of
zero included).

What this checks, and what not: ``make test`` builds the FMU from the same
working tree, so both sides run the same slave and model code, and this is no
oracle of what that code does (the model's and the framework's own tests
are).  It checks the way from the code to the FMU: the FMU's embedded,
renamed copy of the slave, the model and pythonfmu3 (README, "Every FMU runs
its own code"), pythonfmu3's C++ layer and the FMU's native loader answer
every call as the code answers it in process, and :class:`InProcess` is true
to how that C++ layer calls a slave (below).  Under ``make mutate`` the FMU,
built before, keeps the unmutated code while the slave here runs a mutant;
there, and only there, the FMU is an oracle of the unmutated sources.

How the C++ layer (``PySlaveInstance.cpp``, ``fmi_functions.cpp``) calls the
slave, mirrored by :class:`InProcess`:

* instantiation: ``cls(instance_name=..., resources=..., logger=<address>,
  visible=...)``, then ``_get_log_queue()`` once; no message is read after
  the constructor (the first call delivers any);
* every call that enters Python ends with ``clearLogBuffer``: each queued
  message goes to the logger with ``int(status)``, its category ("" for None)
  and text (a ``debug`` one only with debug logging on, as ``loggingOn=True``
  here), then the queue is emptied in place;
* every call returns fmi3OK unless Python raised (fmi3Fatal, and a corrupted
  host; the slave must never raise, so an exception here fails the test);
  ``fmi3DoStep`` returns the result's ``status`` if it has one, else OK for a
  true result and fmi3Discard for a false one, and sets lastSuccessfulTime to
  t + h on OK, to t otherwise;
* getters read exactly ``nValues`` items of the returned list with
  ``PyFloat_AsDouble`` / ``PyLong_AsLong`` (cast to the C type) /
  ``PyObject_IsTrue`` / UTF-8 encoding; ``fmi3GetUInt64`` reads each item's
  ``.value`` and leaves the C value unwritten when there is none (fmpy's
  buffer is zeroed); a list shorter than ``nValues`` would be read past its
  end, which :class:`InProcess` reports as a failure;
* the FMU state is the object ``_get_fmu_state`` returns, kept as is (no
  copy) and passed back to ``_set_fmu_state``; serialization is the class's
  ``_fmu_state_to_bytes`` / ``_fmu_state_from_bytes``;
* ``fmi3EnterInitializationMode`` passes no start time on (no
  ``setup_experiment``); ``fmi3EnterContinuousTimeMode`` does not enter Python.
"""

from __future__ import annotations

import ctypes
import json
import math
import operator
import struct
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from furuta_model import PendulumParameters, parameter_names

from fmu_src.packaging.models import load_slave

FurutaPendulum = load_slave("FurutaPendulum", 3)

ROOT = Path(__file__).resolve().parents[2]
FMU3 = ROOT / "build" / "fmi3" / "FurutaPendulum.fmu"
_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
#: Seed of the random parameters, initial states and torques.
SEED = 20261215
OUT = ["theta1", "theta2", "omega1", "omega2"]
DER = [f"der({n})" for n in OUT]
#: Every variable, in value-reference order.
ALL = ["time", *parameter_names(), *(f"{n}_0" for n in OUT), "tau", *OUT, *DER]
#: A value reference no variable has.
UNKNOWN_VR = 999
TYPES = ("Int32", "Int64", "UInt64", "Boolean", "String")


@pytest.fixture(scope="module")
def fmu3() -> Path:
    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu' (make test does it)")
    return FMU3


def _as_double(x) -> float:
    """PyFloat_AsDouble: a float or anything with __float__ / __index__, else -1.0."""
    t = type(x)
    if hasattr(t, "__float__") or hasattr(t, "__index__"):
        return float(x)
    return -1.0


def _as_long(x) -> int:
    """PyLong_AsLong: an integer (__index__), else -1."""
    try:
        return operator.index(x)
    except TypeError:
        return -1


def _read(refs, n: int, convert) -> list:
    """The C layer's loop ``for i < nValues: PyList_GetItem(refs, i)``."""
    assert isinstance(refs, list), f"the C layer reads a list, got {type(refs).__name__}"
    assert len(refs) >= n, f"the C layer would read {n} items of a list of {len(refs)}"
    return [convert(refs[i]) for i in range(n)]


def _uint64(item) -> int:
    value = getattr(item, "value", None)
    # Not a PyLong: the C value is left unwritten (fmpy's zeroed buffer).
    return ctypes.c_uint64(value).value if isinstance(value, int) else 0


_TYPED_GET = {
    "Int32": lambda x: ctypes.c_int32(_as_long(x)).value,
    "Int64": lambda x: ctypes.c_int64(_as_long(x)).value,
    "UInt64": _uint64,
    "Boolean": lambda x: bool(x),
    "String": lambda x: x.encode("utf-8").decode("utf-8"),
}
_TYPED_SET = {"Int32": int, "Int64": int, "UInt64": int, "Boolean": bool, "String": str}


class InProcess:
    """The working tree's slave class, called as pythonfmu3 0.3.4's C++ layer calls it."""

    LOGGING_ON = True  # Fmu3Instance instantiates with loggingOn=True

    def __init__(self, interface: str):
        # One class serves both interfaces: the C++ layer instantiates it alike for
        # either.  ``logger`` is the address of its C++ logger (unused by the slave),
        # ``resources`` the extracted FMU's folder (read by nothing in the slave).
        self.s = FurutaPendulum(
            instance_name="x", resources=str(ROOT / "resources"), logger=0, visible=0
        )
        self.queue = self.s._get_log_queue()
        self.vr = {v.name: vr for vr, v in self.s.vars.items()}
        self.states = []
        self.delivered = []

    def _clear_log_buffer(self):
        n = len(self.queue)
        for m in self.queue[:n]:
            if not m.debug or self.LOGGING_ON:
                self.delivered.append(
                    (_STATUS[int(m.status)], "" if m.category is None else m.category, m.msg)
                )
        del self.queue[:n]

    def messages(self):
        out, self.delivered = self.delivered, []
        return out

    def call(self, op, *args):
        """(status, value) of one FMI call, as the FMU's binary would return them: the
        FMU's native loader returns the worst status >= error that the slave logged
        during the call when pythonfmu3 returned less (pythonfmu3 returns OK)."""
        before = len(self.delivered)
        status, value = self._pythonfmu3_call(op, *args)
        logged = [_STATUS.index(m[0]) for m in self.delivered[before:]]
        worst = max([s for s in logged if s in (ERROR, FATAL)], default=OK)
        if worst > status and op != "step":
            return worst, None  # fmpy raises on the error status: no value to compare
        return max(status, worst), value

    def _pythonfmu3_call(self, op, *args):
        """(status, value) of one FMI call, as pythonfmu3's C++ layer returns them."""
        s = self.s
        value = None
        if op == "enter":
            s.enter_initialization_mode()
        elif op == "exit":
            s.exit_initialization_mode()
        elif op == "set":
            s.set_float64([self.vr[n] for n in args[0]], [float(v) for v in args[0].values()])
        elif op == "set_vr":
            s.set_float64(list(args[0]), [float(v) for v in args[1]])
        elif op in ("get", "get_vr"):
            vrs = [self.vr[n] for n in args[0]] if op == "get" else list(args[0])
            value = _read(s.get_float64(vrs), len(vrs), _as_double)
        elif op == "typed_get":
            kind, vrs = args
            value = _read(getattr(s, f"get_{kind.lower()}")(list(vrs)), len(vrs), _TYPED_GET[kind])
        elif op == "typed_set":
            kind, vrs, values = args
            getattr(s, f"set_{kind.lower()}")(list(vrs), [_TYPED_SET[kind](v) for v in values])
        elif op == "step":
            t, h = args
            f = s.do_step(t, h)
            if hasattr(f, "status"):
                status = int(f.status)
            else:
                status = OK if f else DISCARD
            terminate = bool(f.terminateSimulation) if hasattr(f, "terminateSimulation") else False
            self._clear_log_buffer()
            # (eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)
            return status, (False, terminate, False, t + h if status == OK else t)
        elif op == "save":
            self.states.append(s._get_fmu_state())
        elif op == "restore":
            s._set_fmu_state(self.states[args[0]])
        elif op == "serialize":
            value = type(s)._fmu_state_to_bytes(self.states[args[0]])
        elif op == "deserialize":
            self.states.append(type(s)._fmu_state_from_bytes(args[0]))
        elif op == "continuous_time_mode":
            return OK, None  # fmi3EnterContinuousTimeMode does not enter Python
        elif op == "time":
            s.set_time(args[0])
        elif op == "get_states":
            value = _read(s.get_continuous_states(), args[0], _as_double)
        elif op == "set_states":
            s.set_continuous_states([float(v) for v in args[0]])
        elif op == "derivatives":
            value = _read(s.get_continuous_state_derivatives(), args[0], _as_double)
        elif op == "n_states":
            value = ctypes.c_size_t(_as_long(s.get_number_of_continuous_states())).value
        elif op == "terminate":
            s.terminate()
        else:
            raise ValueError(op)
        self._clear_log_buffer()
        return OK, value

    def close(self):
        """fmi3FreeInstance calls nothing of the slave (the C++ layer drops its references)."""


class ViaFmpy:
    """The built FMU through Fmu3Instance (fmpy), with a logger that keeps the messages."""

    def __init__(self, fmu_path, interface: str):
        from cosim.fmu import Fmu3Instance

        self._log = []
        self._instance = Fmu3Instance(
            fmu_path,
            "x",
            interface=interface,
            log=lambda _i, status, category, msg: self._log.append((status, category, msg)),
        )
        self.slave = self._instance.slave
        self.vr = self._instance.vr
        self.states = []

    def messages(self):
        out, self._log[:] = list(self._log), []
        return out

    def call(self, op, *args):
        from fmpy.fmi1 import FMICallException
        from fmpy.fmi3 import fmi3Boolean, fmi3Float64

        s = self.slave
        value = None
        try:
            if op == "enter":
                s.enterInitializationMode()
            elif op == "exit":
                s.exitInitializationMode()
            elif op == "set":
                s.setFloat64([self.vr[n] for n in args[0]], [float(v) for v in args[0].values()])
            elif op == "set_vr":
                s.setFloat64(list(args[0]), [float(v) for v in args[1]])
            elif op == "get":
                value = s.getFloat64([self.vr[n] for n in args[0]])
            elif op == "get_vr":
                value = s.getFloat64(list(args[0]))
            elif op == "typed_get":
                kind, vrs = args
                value = getattr(s, f"get{kind}")(list(vrs))
            elif op == "typed_set":
                kind, vrs, values = args
                getattr(s, f"set{kind}")(list(vrs), list(values))
            elif op == "step":
                # The raw call: fmpy's doStep raises on a discard and drops the flags.
                t, h = args
                flags = [fmi3Boolean(False) for _ in range(3)]
                last = fmi3Float64()
                status = s.dll.fmi3DoStep(
                    s.component,
                    t,
                    h,
                    fmi3Boolean(True),
                    *map(ctypes.byref, flags),
                    ctypes.byref(last),
                )
                return status, (*(bool(f.value) for f in flags), last.value)
            elif op == "save":
                self.states.append(s.getFMUState())
            elif op == "restore":
                s.setFMUState(self.states[args[0]])
            elif op == "serialize":
                value = s.serializeFMUState(self.states[args[0]])
            elif op == "deserialize":
                self.states.append(s.deserializeFMUState(args[0]))
            elif op == "continuous_time_mode":
                s.enterContinuousTimeMode()
            elif op == "time":
                s.setTime(args[0])
            elif op == "get_states":
                array = (ctypes.c_double * args[0])()
                s.getContinuousStates(array, args[0])
                value = list(array)
            elif op == "set_states":
                array = (ctypes.c_double * len(args[0]))(*args[0])
                s.setContinuousStates(array, len(args[0]))
            elif op == "derivatives":
                array = (ctypes.c_double * args[0])()
                s.getContinuousStateDerivatives(array, args[0])
                value = list(array)
            elif op == "n_states":
                value = s.getNumberOfContinuousStates()
            elif op == "terminate":
                s.terminate()
            else:
                raise ValueError(op)
        except FMICallException as exc:
            return exc.status, None
        return OK, value

    def close(self):
        for state in self.states:
            self.slave.freeFMUState(state)
        self._instance.close()


def _bits(value):
    """``value`` with every float replaced by its 8 bytes: equality is bit for bit."""
    if isinstance(value, float):
        return struct.pack("<d", value)
    if isinstance(value, (list, tuple)):
        return [_bits(v) for v in value]
    return value


def same_answers(fmu_path, calls, interface="co-simulation"):
    """Run ``calls`` on both; assert equal statuses, values and messages after every call.

    Returns the in-process answers (status, value), for checks of their own.
    """
    a, b = InProcess(interface), ViaFmpy(fmu_path, interface)
    answers = []
    try:
        for i, (op, *args) in enumerate(calls):
            got, want = a.call(op, *args), b.call(op, *args)
            assert _bits(got) == _bits(want), (i, op, args, got, want)
            assert a.messages() == b.messages(), (i, op, args)
            answers.append(got)
    finally:
        a.close()
        b.close()
    return answers


def init(**values):
    calls = [("get", ALL), ("enter",)]
    if values:
        calls += [("set", values), ("get", ALL)]
    return calls + [("exit",), ("get", ALL)]


def steps(t0, taus, h=0.01):
    calls = []
    for k, tau in enumerate(taus):
        calls += [("set", {"tau": tau}), ("step", t0 + k * h, h), ("get", ALL)]
    return calls


def _random_setup(rng) -> dict:
    p = dict(
        m2=rng.uniform(0.1, 1.5),
        l1=rng.uniform(0.02, 0.3),
        l2=rng.uniform(0.05, 0.4),
        I1=rng.uniform(5e-4, 1e-2),
        I2=rng.uniform(5e-4, 1e-2),
        c1=rng.uniform(0.0, 0.02),
        c2=rng.uniform(0.0, 0.02),
        g=rng.uniform(5.0, 15.0),
    )
    x0 = rng.uniform(-1.0, 1.0, 4)
    return {**p, **{f"{n}_0": float(v) for n, v in zip(OUT, x0)}}


# -- Co-Simulation ----------------------------------------------------------------


@pytest.mark.parametrize("case", range(3))
def test_steps_with_random_torques_states_and_rollback(fmu3, case):
    rng = np.random.default_rng(SEED + case)
    taus = rng.uniform(-0.1, 0.1, 30).tolist()
    h = (0.01, 0.0125, 0.035)[case]  # 2, 3 and 7 substeps of 5 ms
    calls = init(**_random_setup(rng)) + steps(0.0, taus[:15], h) + [("save",)]
    calls += steps(15 * h, taus[15:], h) + [("serialize", 0)]
    calls += [("restore", 0), ("get", ALL)] + steps(15 * h, taus[15:], h)
    calls += [("restore", 0), ("step", 20 * h, h)]  # the restored time: not 20 h
    calls += [("terminate",)]
    answers = same_answers(fmu3, calls)
    # Independent of the FMU: the serialized state is the JSON of the variables.
    state = json.loads(answers[calls.index(("serialize", 0))][1])
    assert state["_refusal"] == "" and state["_started"] is True


def test_a_serialized_state_restores_into_a_fresh_instance(fmu3):
    rng = np.random.default_rng(SEED + 10)
    setup = _random_setup(rng)
    taus = rng.uniform(-0.1, 0.1, 12).tolist()
    first = same_answers(fmu3, init(**setup) + steps(0.0, taus[:6]) + [("save",), ("serialize", 0)])
    blob = first[-1][1]
    calls = [("deserialize", blob), ("restore", 0), ("get", ALL)] + steps(0.06, taus[6:])
    calls += [("step", 0.0, 0.01)]  # started: the time must be contiguous
    same_answers(fmu3, calls)


@pytest.mark.parametrize(
    "t,h,tau",
    [
        (0.01, 0.0, 0.0),
        (0.01, -0.01, 0.0),
        (0.01, math.nan, 0.0),
        (0.01, math.inf, 0.0),
        (0.01, -math.inf, 0.0),
        (0.01, math.nextafter(5000.0, math.inf), 0.0),
        (0.01, 1e300, 0.0),
        (0.5, 0.01, 0.0),
        (0.0, 0.01, 0.0),
        (0.01 + 2e-9, 0.01, 0.0),
        (0.01 + 5e-10, 0.01, 0.0),
        (0.01, 0.01, math.inf),
        (0.01, 0.01, -math.inf),
        (0.01, 0.01, math.nan),
        (0.01, 0.01, 1e300),
        (0.01, 0.01, -1e300),
        (0.01, 0.01, 1e154),
    ],
)
def test_refused_or_discarded_steps(fmu3, t, h, tau):
    """After one step from 0: a bad step size, time or torque is refused (error, discard),
    a step whose state becomes non-finite is discarded (discard) with the state kept;
    a good step from t = 0.01 s follows either way."""
    calls = init(theta2_0=0.2) + steps(0.0, [0.01])
    calls += [("set", {"tau": tau}), ("step", t, h), ("get", ALL)] + steps(0.01, [0.02, 0.0])
    same_answers(fmu3, calls)


@pytest.mark.parametrize("tau", [1e300, 1e154])
def test_a_discarded_first_step_leaves_the_time_free(fmu3, tau):
    """Discarded before any step succeeded: the next step may start at any time."""
    calls = init() + [("set", {"tau": tau}), ("step", 0.0, 0.01), ("get", ALL)]
    calls += steps(3.0, [0.0, 0.01]) + [("step", 0.0, 0.01)]
    same_answers(fmu3, calls)


def test_the_first_step_sets_the_time(fmu3):
    """pythonfmu3 does not pass the start time on: the first step may start anywhere."""
    same_answers(
        fmu3, init() + steps(5.0, [0.01, 0.02]) + [("step", 6.0, 0.01)] + steps(5.02, [0.0])
    )


def test_steps_before_and_during_initialization_are_refused(fmu3):
    calls = [
        ("set", {"tau": 0.01}),
        ("step", 0.0, 0.01),
        ("get", ALL),
        ("enter",),
        ("step", 0.0, 0.01),
        ("get", ALL),
        ("exit",),
    ] + steps(0.0, [0.01])
    same_answers(fmu3, calls)


@pytest.mark.parametrize(
    "name,value",
    [
        ("m2", -1.0),
        ("m2", 0.0),
        ("l1", 0.0),
        ("l2", math.inf),
        ("I1", -0.1),
        ("I2", math.nan),
        ("g", 0.0),
        ("c1", -0.001),
        ("c2", math.nan),
        ("theta1_0", math.nan),
        ("theta2_0", math.inf),
        ("omega1_0", -math.inf),
        ("omega2_0", math.nan),
    ],
)
def test_invalid_parameters_refused_at_initialization(fmu3, name, value):
    """Refused at exitInitializationMode; every step and derivative after it is refused,
    and no parameter can be set any more."""
    calls = init(**{name: value}) + [("get", DER)] + steps(0.0, [0.0, 0.01])
    calls += [("set", {"m2": 0.5}), ("set", {"tau": 0.1}), ("get", ALL), ("exit",)]
    calls += steps(0.0, [0.0])
    same_answers(fmu3, calls)


def test_initial_value_setters_update_the_outputs_only_before_initialization(fmu3):
    calls = [
        ("get", ALL),
        ("set", {"theta2_0": 0.3, "omega2_0": -0.4}),
        ("get", ALL),
        ("enter",),
        ("set", {"theta1_0": 0.1, "omega1_0": 0.2}),
        ("get", ALL),
        ("exit",),
        ("get", ALL),
        ("set", {"theta1_0": 0.5, "theta2_0": 0.6}),
        ("get", ALL),
    ]
    calls += steps(0.0, [0.0]) + [("set", {"omega1_0": 1.0}), ("get", ALL)]
    same_answers(fmu3, calls)


@pytest.mark.parametrize("when", ["instantiated", "initialization", "after"])
def test_forbidden_float64_access_is_refused(fmu3, when):
    """Outputs, the time, derivatives, fixed parameters after initialization, unknown
    value references, a wrong number of values: a message, nothing set, NaN read."""
    vr = {v.name: k for k, v in FurutaPendulum(instance_name="v").vars.items()}
    calls = {"instantiated": [], "initialization": [("enter",)], "after": [("enter",), ("exit",)]}[
        when
    ]
    for name in ("theta1", "omega2", "time", "der(omega1)", "m2", "theta2_0", "tau"):
        calls += [("set", {name: 0.25}), ("get", ALL)]
    calls += [("set", {"tau": 0.1, "theta1": 0.2}), ("set", {"g": 5.0, "m2": 0.3}), ("get", ALL)]
    calls += [
        ("set_vr", [UNKNOWN_VR], [1.0]),
        ("set_vr", [vr["tau"], UNKNOWN_VR, 1000], [1.0, 2.0, 3.0]),
        ("set_vr", [vr["tau"]], [1.0, 2.0]),
        ("set_vr", [vr["tau"], vr["m2"]], [1.0]),
        ("set_vr", [], [1.0]),
        ("set_vr", [vr["tau"]], []),
        ("set_vr", [], []),
        ("get_vr", [UNKNOWN_VR]),
        ("get_vr", [vr["theta1"], UNKNOWN_VR, 1000]),
        ("get_vr", []),
        ("get", ALL),
    ]
    calls += steps(0.0, [0.0]) if when == "after" else []
    same_answers(fmu3, calls)


@pytest.mark.parametrize("kind", TYPES)
def test_every_typed_access_of_a_type_the_fmu_lacks_is_refused(fmu3, kind):
    value = {"Int32": 7, "Int64": -7, "UInt64": 7, "Boolean": True, "String": "seven"}[kind]
    calls = []
    for phase in ([], [("enter",)], [("exit",)]):
        calls += phase
        calls += [
            ("typed_get", kind, [15]),
            ("typed_get", kind, [1, 15, UNKNOWN_VR]),
            ("typed_get", kind, []),
            ("typed_set", kind, [15], [value]),
            ("typed_set", kind, [13, UNKNOWN_VR], [value, value]),
            ("get", ALL),
        ]
    same_answers(fmu3, calls + steps(0.0, [0.01]))


# -- FMU state ----------------------------------------------------------------------


def test_rollbacks_carry_the_refusal_and_the_started_flag(fmu3):
    calls = [("save",)] + init(theta2_0=0.1) + [("save",)]  # 0: instantiated, 1: ready
    calls += steps(2.0, [0.01, 0.02]) + [("save",)]  # 2: started at 2.0 s
    calls += steps(2.02, [0.0]) + [("restore", 1), ("get", ALL)]
    calls += steps(7.0, [0.01])  # not started: any time
    calls += [("restore", 2), ("get", ALL), ("step", 7.01, 0.01)]  # started: refused
    calls += steps(2.02, [0.0])
    calls += [("restore", 0), ("get", ALL)] + steps(0.0, [0.01])  # not initialized
    calls += [("set", {"m2": 0.7, "theta2_0": 0.2}), ("get", ALL), ("enter",), ("exit",)]
    calls += [("get", ALL)] + steps(0.0, [0.01])
    calls += [("serialize", 0), ("serialize", 1), ("serialize", 2)]  # the flags as saved
    same_answers(fmu3, calls)


def test_a_refused_initialization_stays_refused_after_a_rollback(fmu3):
    calls = init(m2=-1.0) + [("save",)] + steps(0.0, [0.0]) + [("restore", 0), ("get", ALL)]
    calls += steps(0.0, [0.0]) + [("get", DER)]
    same_answers(fmu3, calls)


@pytest.mark.parametrize("name,value", [("m2", -1.0), ("g", math.nan), ("theta2_0", math.inf)])
def test_restoring_a_state_with_invalid_parameters_is_refused(fmu3, name, value):
    """A serialized state edited to hold an invalid parameter: restored, it is refused
    (an error message), and so is every step and derivative after it."""
    setup = init(theta2_0=0.2) + steps(0.0, [0.01]) + [("save",), ("serialize", 0)]
    blob = same_answers(fmu3, setup)[-1][1]
    state = json.loads(blob)
    assert state[name] != value
    state[name] = value
    edited = json.dumps(state).encode("utf-8")
    calls = setup + [("deserialize", edited), ("restore", 1), ("get", ALL)]
    calls += steps(0.01, [0.0]) + [("get", DER), ("restore", 0), ("get", ALL)]
    calls += steps(0.01, [0.0])  # the refusal is part of the state now restored
    same_answers(fmu3, calls)


# -- Model Exchange -------------------------------------------------------------------

ME = "model-exchange"


def test_model_exchange_states_and_derivatives(fmu3):
    rng = np.random.default_rng(SEED + 20)
    setup = _random_setup(rng)
    calls = [
        ("n_states",),
        ("get_states", 4),
        ("derivatives", 4),
        ("enter",),
        ("set", setup),
        ("get_states", 4),
        ("derivatives", 4),
        ("get", ALL),
        ("set", {"m2": -1.0}),
        ("derivatives", 4),
        ("get", DER),
        ("set", {"m2": 0.3, "tau": 0.05}),
        ("derivatives", 4),
        ("set", {"theta2_0": math.nan}),
        ("derivatives", 4),
        ("set", {"theta2_0": 0.1}),
        ("exit",),
        ("continuous_time_mode",),
        ("n_states",),
    ]
    for k in range(8):
        x = rng.uniform(-2.0, 2.0, 4).tolist()
        calls += [
            ("time", 0.1 * k),
            ("set", {"tau": float(rng.uniform(-0.2, 0.2))}),
            ("set_states", x),
            ("get_states", 4),
            ("derivatives", 4),
            ("get", ALL),
        ]
    calls += [
        ("set_states", [0.1, 0.2, 0.3]),
        ("get_states", 4),
        ("set_states", [0.1, 0.2, 0.3, 0.4, 0.5]),
        ("get_states", 4),
        ("get_states", 2),
        ("set", {"tau": math.nan}),
        ("derivatives", 4),
        ("get", ALL),
        ("set", {"tau": math.inf}),
        ("derivatives", 4),
        ("set", {"tau": 0.0}),
        ("set_states", [0.0, math.nan, 0.0, 0.0]),
        ("derivatives", 4),
        ("get", ALL),
        ("save",),
        ("set_states", [0.0, 0.1, 0.0, 0.0]),
        ("restore", 0),
        ("get", ALL),
        ("derivatives", 4),
        ("terminate",),
    ]
    same_answers(fmu3, calls, ME)


def test_model_exchange_after_a_refused_initialization(fmu3):
    calls = [
        ("enter",),
        ("set", {"l2": -0.2}),
        ("derivatives", 4),
        ("exit",),
        ("derivatives", 4),
        ("get", ALL),
        ("set_states", [0.0, 0.1, 0.0, 0.0]),
        ("derivatives", 4),
        ("save",),
        ("restore", 0),
        ("derivatives", 4),
    ]
    same_answers(fmu3, calls, ME)


def test_model_exchange_rollback_to_initialization_mode(fmu3):
    """Restored to before the end of initialization, the derivatives follow the
    parameters as set again."""
    calls = [
        ("enter",),
        ("set", {"m2": 0.4}),
        ("save",),
        ("exit",),
        ("set", {"tau": 0.1}),
        ("derivatives", 4),
        ("restore", 0),
        ("derivatives", 4),
        ("set", {"m2": 0.6}),
        ("derivatives", 4),
        ("set", {"I1": 0.0}),
        ("derivatives", 4),
        ("get", DER),
    ]
    same_answers(fmu3, calls, ME)


# -- the model description ----------------------------------------------------------


def _tree(element):
    """Tag, attributes and children of ``element`` (the layout whitespace left out)."""
    return element.tag, dict(element.attrib), [_tree(child) for child in element]


def _values(tree):
    """``tree`` with each ``start`` as the double it reads as: the build rewrites the
    text (repr, the shortest round trip; pythonfmu3 writes %.16g)."""
    tag, attrib, children = tree
    if "start" in attrib:
        attrib = {**attrib, "start": float(attrib["start"])}
    return tag, attrib, [_values(c) for c in children]


def test_the_slave_describes_itself_as_its_built_fmu(fmu3):
    """pythonfmu3's XML of the working tree's slave and the built FMU's
    modelDescription.xml agree on the model's attributes, units, default experiment,
    every variable (all its attributes) and the structure; the build adds only the
    volatile token and date and the ``dependencies`` (fmu_src/packaging/complete_fmi3.py),
    and writes each start value's text anew (the same double)."""
    import zipfile

    slave = FurutaPendulum(instance_name="x")
    # pythonfmu3 0.3.4 writes the start of a parameter or an input from its getter
    # (to_xml overwrites the declared one): checked before, the declared start is the
    # value, so that a pythonfmu3 that writes the declared start writes the same.
    for v in slave.vars.values():
        if v.causality.name in ("parameter", "input"):
            assert v.start is not None and _bits(v.start) == _bits(v.getter()), v.name
    mine = slave.to_xml()
    with zipfile.ZipFile(fmu3) as z:
        built = ElementTree.fromstring(z.read("modelDescription.xml"))
    volatile = ("instantiationToken", "generationDateAndTime")
    assert {k: v for k, v in mine.attrib.items() if k not in volatile} == {
        k: v for k, v in built.attrib.items() if k not in volatile
    }
    assert [e.tag for e in mine] == [e.tag for e in built]
    for section in ("UnitDefinitions", "LogCategories", "DefaultExperiment", "ModelVariables"):
        assert _values(_tree(mine.find(section))) == _values(_tree(built.find(section))), section
    strip = ("dependencies", "dependenciesKind")
    assert [
        (e.tag, {k: v for k, v in e.attrib.items() if k not in strip})
        for e in mine.find("ModelStructure")
    ] == [
        (e.tag, {k: v for k, v in e.attrib.items() if k not in strip})
        for e in built.find("ModelStructure")
    ]
    # An oracle of its own: the defaults are those of the model package.
    start = {v.get("name"): v.get("start") for v in mine.find("ModelVariables")}
    for name in parameter_names():
        assert float(start[name]) == getattr(PendulumParameters(), name), name


def test_a_refused_typed_get_returns_the_neutral_values_and_a_warning_reaches_the_log():
    """What the adapter promises a direct caller (the C layer does not compare values
    after an error status): one neutral value per reference, 0, False or "", with the
    refusal at status error; log_warning logs at status warning."""
    s = FurutaPendulum(instance_name="x", resources=str(ROOT / "resources"), logger=0, visible=0)
    queue = s._get_log_queue()
    assert s.get_int32([15, UNKNOWN_VR]) == [0, 0]
    assert s.get_int64([15]) == [0] and s.get_uint64([15, 1]) == [0, 0]
    assert s.get_boolean([15]) == [False] and s.get_string([15]) == [""]
    assert [int(m.status) for m in queue] == [ERROR] * 5
    assert queue[2].msg == "fmi3GetUInt64 refused: the FMU has Float64 variables only"
    del queue[:]
    s.log_warning("look here")
    assert [(int(m.status), m.msg) for m in queue] == [(WARNING, "look here")]


def test_derivatives_at_a_state_that_is_not_finite_are_nan_as_in_c():
    """math.sin(inf) raises where C's sin gives NaN: the derivatives are NaN, not a raise."""
    s = FurutaPendulum(instance_name="x", resources=str(ROOT / "resources"), logger=0, visible=0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    s.set_continuous_states([0.0, math.inf, 0.0, 0.0])
    got = s.get_continuous_state_derivatives()
    assert len(got) == 4 and all(math.isnan(v) for v in got)


def test_an_fmi3_adapter_takes_float64_variables_only():
    """A table with an Integer variable (the controller's variant) cannot make an FMI 3.0
    pythonfmu slave: the adapter names the variable."""
    from furuta_fmi.fmi3 import TableSlave3
    from furuta_fmi.variables import TableError
    from furuta_fmus.SmcAnnController import TABLE

    hooks = {
        "build_model": lambda self: "",
        "step_problem": lambda self, t, h: "",
        "advance_model": lambda self, t, h: "",
        "derivative_problem": lambda self, before: ("", None),
        "derivatives": lambda self, params: [],
    }
    made = type("Controller3", (TableSlave3,), {"TABLE": TABLE, **hooks})
    with pytest.raises(TableError) as info:
        made(instance_name="x", resources="", logger=0, visible=0)
    assert str(info.value) == "variant: the FMI 3.0 adapter has Float64 variables only"


def test_a_float64_set_names_the_first_reference_it_cannot_take():
    s = FurutaPendulum(instance_name="x", resources=str(ROOT / "resources"), logger=0, visible=0)
    queue = s._get_log_queue()
    vr = {v.name: r for r, v in s.vars.items()}
    s.set_float64([vr["m2"], vr["theta2"]], [0.5, 0.1])
    assert [m.msg for m in queue] == [
        "fmi3SetFloat64 refused: theta2 (output) cannot be set; nothing set"
    ]
