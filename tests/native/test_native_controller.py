"""The native controller FMUs (``build/native/[fmi3/]SmcAnnController.fmu``) against their sources.

Oracles:

* the pythonfmu controller ``build/SmcAnnController.fmu`` (FMI 2.0), which runs
  :class:`controllers.SlidingModeController` in the FMU's own Python, and that
  class in this process: the native C is translated from
  :func:`controllers.law.control` with Python's order of operations, so on
  x86_64-linux the outputs, and the RBF weights behind them, must be the same
  bits, and every refusal the same message at the same status;
* the pythonfmu controller's modelDescription: the same variables, value
  references, start values, units and documentation;
* a build from a copy of the source tree with one gain rule changed: both
  native editions must change, and alike.

Every run here loads the built FMUs' linux binaries through fmpy (the master's
:mod:`cosim.fmu` instances, raw FMI calls on them), never the working tree's code.
"""

from __future__ import annotations

import ctypes
import math
import os
import random
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest
from furuta_fmus.SmcAnnController import MODEL_PARAMETERS, parameter_values
from furuta_model import PendulumParameters

from controllers import ControlDivergence, ControllerGains, SlidingModeController, Variant
from cosim.fmu import Fmu3Instance, FmuInstance, fmi_version

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build"
NATIVE = {
    2: BUILD / "native" / "SmcAnnController.fmu",
    3: BUILD / "native" / "fmi3" / "SmcAnnController.fmu",
}
PYTHONFMU = BUILD / "SmcAnnController.fmu"
INPUTS = ("theta1", "theta2", "omega1", "omega2")
OUTPUTS = ("tau", "s", "d_hat", "kappa")
SEED = 27_2026
#: Random cases per FMI version (all three variants in turn) and sampling instants per case.
N_CASES, N_STEPS = 30, 40
TIMEOUT = 900  # safety net of a build or a host run [s]
#: FMI 2.0 and 3.0 status codes (the same numbers; the log names them).
WARNING, ERROR = 1, 3


def _need(*paths: Path) -> None:
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        pytest.skip(f"{', '.join(missing)} not built: run 'make fmu' (make test does it)")


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def version(request) -> int:
    _need(NATIVE[request.param], PYTHONFMU)
    return request.param


def _quiet(*_args) -> None:
    pass


class _Raw:
    """One instance of a controller FMU and its FMI calls by name, through fmpy's loaded
    binary: each call returns its status (no exceptions); the log is kept."""

    def __init__(self, fmu: Path):
        self.messages = []
        self.three = fmi_version(fmu).startswith("3")
        cls = Fmu3Instance if self.three else FmuInstance
        self.inst = cls(
            fmu, "c", log=lambda _i, status, _c, message: self.messages.append((status, message))
        )
        self.dll, self.c = self.inst.dll, self.inst.component
        self.types = self.inst.types

    def close(self) -> None:
        self.inst.close()

    def _vrs(self, names):
        return (ctypes.c_uint * len(names))(
            *(self.inst.vr[n] if isinstance(n, str) else n for n in names)
        )

    def enter(self) -> int:
        if self.three:
            return self.dll.fmi3EnterInitializationMode(self.c, False, 0.0, 0.0, False, 0.0)
        self.dll.fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0)
        return self.dll.fmi2EnterInitializationMode(self.c)

    def exit(self) -> int:
        return (
            self.dll.fmi3ExitInitializationMode
            if self.three
            else self.dll.fmi2ExitInitializationMode
        )(self.c)

    def terminate(self) -> int:
        return (self.dll.fmi3Terminate if self.three else self.dll.fmi2Terminate)(self.c)

    def step(self, t: float, h: float) -> int:
        if self.three:
            flags = [ctypes.c_bool() for _ in range(3)]
            last = ctypes.c_double()
            return self.dll.fmi3DoStep(
                self.c,
                ctypes.c_double(t),
                ctypes.c_double(h),
                True,
                *map(ctypes.byref, flags),
                ctypes.byref(last),
            )
        return self.dll.fmi2DoStep(self.c, ctypes.c_double(t), ctypes.c_double(h), 1)

    def set(self, name, value) -> int:
        vrs = self._vrs([name])
        if isinstance(value, int):
            v = (ctypes.c_int * 1)(value)
            return (
                self.dll.fmi3SetInt32(self.c, vrs, 1, v, 1)
                if self.three
                else self.dll.fmi2SetInteger(self.c, vrs, 1, v)
            )
        v = (ctypes.c_double * 1)(value)
        return (
            self.dll.fmi3SetFloat64(self.c, vrs, 1, v, 1)
            if self.three
            else self.dll.fmi2SetReal(self.c, vrs, 1, v)
        )

    def set_reals(self, names, values) -> int:
        vrs, v = self._vrs(names), (ctypes.c_double * len(names))(*values)
        return (
            self.dll.fmi3SetFloat64(self.c, vrs, len(names), v, len(names))
            if self.three
            else self.dll.fmi2SetReal(self.c, vrs, len(names), v)
        )

    def get(self, names):
        vrs, v = self._vrs(names), (ctypes.c_double * len(names))()
        status = (
            self.dll.fmi3GetFloat64(self.c, vrs, len(names), v, len(names))
            if self.three
            else self.dll.fmi2GetReal(self.c, vrs, len(names), v)
        )
        return status, tuple(v)

    def get_integer(self, name):
        vrs, v = self._vrs([name]), (ctypes.c_int * 1)()
        status = (
            self.dll.fmi3GetInt32(self.c, vrs, 1, v, 1)
            if self.three
            else self.dll.fmi2GetInteger(self.c, vrs, 1, v)
        )
        return status, v[0]


# -- the same bits ---------------------------------------------------------------------------


def _random_case(rng: random.Random, case: int):
    """A variant, random gains, a random model of the plant, a set-point and measured states."""
    variant = list(Variant)[case % 3]
    gains = ControllerGains(
        alpha_a=rng.choice([-1, 1]) * rng.uniform(0.02, 0.5),
        alpha_u=rng.uniform(0.5, 2.0),
        lambda_a=rng.uniform(-0.5, 0.5),
        lambda_u=rng.uniform(0.5, 10.0),
        phi=rng.uniform(0.05, 1.0),
        psi=rng.uniform(0.2, 1.0),
        zeta=rng.uniform(0.0, 1.0),
        delta=rng.uniform(0.0, 1.0),
        eta=rng.uniform(10.0, 2000.0),
    )
    model = (
        PendulumParameters()
        .model_estimate(rng.uniform(-0.3, 0.3))
        .with_values(
            tau_max=rng.choice([math.inf, rng.uniform(0.1, 1.0)]), omega_c=rng.uniform(0.005, 0.1)
        )
    )
    period = rng.choice([0.001, 0.005, 0.01, 0.02])
    # states near the set-point, where s falls among the RBF centres and the network learns
    ref = rng.uniform(-0.02, 0.02)
    states = [tuple(rng.uniform(-0.02, 0.02) for _ in range(4)) for _ in range(N_STEPS)]
    return variant, gains, model, period, ref, states


def _fmu_run(fmu: Path, params: dict, period: float, states) -> list[tuple]:
    """(tau, s, d_hat, kappa) at each instant: inputs set, outputs read, doStep."""
    raw = _Raw(fmu)
    try:
        assert raw.enter() == 0
        for name, value in params.items():
            integer = raw.types[name] in ("Integer", "Int32")
            assert raw.set(name, int(value) if integer else float(value)) == 0, name
        assert raw.exit() == 0, raw.messages
        rows = []
        for k, x in enumerate(states):
            assert raw.set_reals(INPUTS, x) == 0
            status, out = raw.get(OUTPUTS)
            assert status == 0, raw.messages
            rows.append(out)
            assert raw.step(k * period, period) == 0, raw.messages
        return rows
    finally:
        raw.close()


def test_the_native_controller_computes_the_pythonfmu_controllers_bits(version):
    """>= 25 random cases per FMI version, every variant, the network adapting over a run."""
    rng = random.Random(SEED + version)
    adapted = 0
    for case in range(N_CASES):
        variant, gains, model, period, ref, states = _random_case(rng, case)
        params = parameter_values(variant, gains, ref, period, model)
        ctl = SlidingModeController(model, gains, variant, dt=period, theta1_ref=ref)
        expected = [tuple(ctl.step(x)[:4]) for x in states]
        native = _fmu_run(NATIVE[version], params, period, states)
        pythonfmu = _fmu_run(PYTHONFMU, params, period, states)
        assert native == pythonfmu == expected, f"case {case} ({variant.value})"
        if variant is Variant.SMC_ANN:
            # the network learnt: d_hat moved, and the weights differ from the first ones
            assert len({row[2] for row in native}) > N_STEPS // 2
            assert max(abs(row[2]) for row in native) > 1e-6
            adapted += any(w != 0.0 for w in ctl.weights)
    assert adapted == N_CASES // 3


def test_a_sampled_output_holds_until_an_input_is_set(version):
    """doStep commits the adapted weights; the outputs stay those of t_k until an input is
    set (SmcAnnController/model.py), and a step without a new input adapts nothing."""
    runs = {}
    for fmu in (NATIVE[version], PYTHONFMU):
        raw = _Raw(fmu)
        try:
            raw.enter(), raw.exit()
            x = (0.1, -0.2, 0.3, 0.05)
            rows = [
                raw.set_reals(INPUTS, x),
                raw.get(OUTPUTS),
                raw.step(0.0, 0.01),
                raw.get(OUTPUTS),
                raw.step(0.01, 0.01),
                raw.get(OUTPUTS),
                raw.set_reals(INPUTS, x),
                raw.get(OUTPUTS),
            ]
            runs[fmu] = rows
        finally:
            raw.close()
    native, pythonfmu = runs.values()
    assert native == pythonfmu
    assert native[1] == native[3] == native[5] != native[7]  # d_hat after the first update


# -- the same variables, the same documentation ------------------------------------------------


def _variables(fmu: Path) -> list[tuple]:
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    rows = []
    if root.get("fmiVersion").startswith("2"):
        for sv in root.iter("ScalarVariable"):
            typed = sv[0]
            rows.append(
                (
                    sv.get("name"),
                    sv.get("valueReference"),
                    sv.get("causality"),
                    sv.get("variability"),
                    sv.get("initial"),
                    sv.get("description"),
                    {"Real": "Float64", "Integer": "Int32"}[typed.tag],
                    typed.get("start"),
                    typed.get("unit"),
                )
            )
    else:
        for v in root.find("ModelVariables"):
            rows.append(
                (
                    v.get("name"),
                    v.get("valueReference"),
                    v.get("causality"),
                    v.get("variability"),
                    v.get("initial"),
                    v.get("description"),
                    v.tag,
                    v.get("start"),
                    v.get("unit"),
                )
            )
    return rows


def test_the_native_controllers_variables_are_the_pythonfmu_controllers(version):
    expected = _variables(PYTHONFMU)
    native = _variables(NATIVE[version])
    if version == 3:  # and FMI 3.0's independent variable, last
        assert native[-1][:3] == ("time", str(len(expected)), "independent")
        native = native[:-1]
    assert native == expected
    names = [row[0] for row in expected]
    # the controller's model carries every plant parameter it is built from
    assert {"tau_max_hat", "omega_c_hat"} <= set(names)
    assert set(MODEL_PARAMETERS.values()) <= set(names)


def _members(fmu: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(fmu) as z:
        return {n: z.read(n) for n in z.namelist()}


def test_the_native_controller_offers_co_simulation_and_the_same_documentation(version):
    native, pythonfmu = _members(NATIVE[version]), _members(PYTHONFMU)
    root = ET.fromstring(native["modelDescription.xml"])
    assert [el.tag for el in root if el.tag in ("CoSimulation", "ModelExchange")] == [
        "CoSimulation"
    ]
    docs = {n for n in pythonfmu if n.startswith("documentation/") or n.endswith(".png")}
    assert docs
    if version == 2:  # the same FMI 2.0 layout: the same files, byte for byte
        assert {n: native[n] for n in docs} == {n: pythonfmu[n] for n in docs}
    else:  # FMI 3.0 keeps the icon under terminalsAndIcons/
        assert native["terminalsAndIcons/icon.png"] == pythonfmu["model.png"]
    assert any(n.startswith("sources/") and n.endswith("model.c") for n in native)
    assert not any(n.startswith("binaries/") and "python" in n.lower() for n in native)


# -- the same refusals ---------------------------------------------------------------------------

INF, NAN = math.inf, math.nan
REFUSAL_CASES = {
    "gain not positive": [
        ("enter",),
        ("set", "phi", 0.0),
        ("exit",),
        ("step", 0.0, 0.01),
        ("get", "tau"),
    ],
    "gain not finite": [("enter",), ("set", "eta", INF), ("exit",)],
    "gain zero": [("enter",), ("set", "alpha_a", 0.0), ("exit",)],
    "gain negative": [("enter",), ("set", "delta", -1.0), ("exit",)],
    "model mass": [("enter",), ("set", "m2_hat", -1.0), ("exit",), ("step", 0.0, 0.01)],
    "model torque limit": [("enter",), ("set", "tau_max_hat", 0.0), ("exit",)],
    "model friction scale": [("enter",), ("set", "omega_c_hat", NAN), ("exit",)],
    "model and gain: the model first": [
        ("enter",),
        ("set", "phi", -1.0),
        ("set", "g_hat", INF),
        ("exit",),
    ],
    "variant": [("enter",), ("set", "variant", 3), ("exit",), ("get_integer", "variant")],
    "variant negative": [("enter",), ("set", "variant", -1), ("exit",)],
    "sampling period": [("enter",), ("set", "sample_period", NAN), ("exit",)],
    "set-point": [("enter",), ("set", "theta1_ref", INF), ("exit",)],
    "wrong type": [
        ("set", "variant", 1.0),
        ("set", "phi", 2),
        ("get_integer", "tau"),
        ("get", "variant"),
    ],
    "step before initialization": [("step", 0.0, 0.01), ("get", "tau")],
    "step size": [
        ("enter",),
        ("exit",),
        ("step", 0.0, 0.02),
        ("step", 0.0, 0.0),
        ("step", 0.0, NAN),
        ("step", 0.0, 0.01 * (1 + 1e-12)),
        ("get", "tau"),
    ],
    "communication point": [
        ("enter",),
        ("exit",),
        ("step", 0.5, 0.01),
        ("step", 0.0, 0.01),
        ("step", 0.0, 0.01),
    ],
    "state not finite": [
        ("enter",),
        ("exit",),
        ("set", "omega2", NAN),
        ("get", "tau"),
        ("get", "kappa"),
        ("step", 0.0, 0.01),
        ("set", "omega2", 0.0),
        ("step", 0.0, 0.01),
        ("get", "tau"),
    ],
    # M_s = alpha_a b1 + alpha_u b2 rounds to 0.0: the smallest alpha_a, a heavy base
    "no torque moves s": [
        ("enter",),
        ("set", "alpha_u", 0.0),
        ("set", "alpha_a", 5e-324),
        ("set", "I1_hat", 1000.0),
        ("exit",),
        ("set", "theta2", 0.3),
        ("get", "tau"),
        ("step", 0.0, 0.01),
    ],
    # finite, but the law's outputs overflow (the pythonfmu edition's z ** 2 raised OverflowError)
    "outputs not finite": [
        ("enter",),
        ("exit",),
        ("step", 0.0, 0.01),
        ("set", "theta1", 1e200),
        ("set", "theta2", 1e200),
        ("set", "omega1", 1e200),
        ("set", "omega2", 1e200),
        ("get", "tau"),
        ("get", "s"),
        ("step", 0.01, 0.01),
        ("set", "theta1", 0.0),
        ("set", "theta2", 0.0),
        ("set", "omega1", 0.0),
        ("set", "omega2", 0.0),
        ("step", 0.01, 0.01),
        ("get", "tau"),
    ],
    "unknown value reference": [("get", 999_999), ("set", 999_999, 1.0)],
    "exit twice": [("enter",), ("exit",), ("exit",), ("step", 0.0, 0.01)],
    "terminated": [
        ("enter",),
        ("exit",),
        ("step", 0.0, 0.01),
        ("terminate",),
        ("step", 0.01, 0.01),
        ("get", "tau"),
    ],
    "outputs before initialization": [("get", "tau"), ("enter",), ("get", "s")],
}


def _transcript(fmu: Path, ops) -> list:
    raw = _Raw(fmu)
    try:
        lines = []
        for op, *args in ops:
            before = len(raw.messages)
            if op == "get":
                status, values = raw.get(args)
                result = (status, [repr(v) for v in values])
            else:
                result = getattr(raw, op)(*args)
            lines.append(((op, *args), result, raw.messages[before:]))
        return lines
    finally:
        raw.close()


@pytest.mark.parametrize("case", list(REFUSAL_CASES))
def test_the_native_controller_refuses_as_the_pythonfmu_controller(case):
    """FMI 2.0: the same status and the same messages, call after call."""
    _need(NATIVE[2], PYTHONFMU)
    native = _transcript(NATIVE[2], REFUSAL_CASES[case])
    assert native == _transcript(PYTHONFMU, REFUSAL_CASES[case])
    if case != "outputs before initialization":  # NaN there, without a message
        assert any(messages for _, _, messages in native)  # the case refuses something


@pytest.mark.parametrize("case", list(REFUSAL_CASES))
def test_the_fmi3_native_controller_refuses_with_the_same_messages(case):
    """FMI 3.0 has no pythonfmu controller: the same refusals as the FMI 2.0 native edition,
    in the same words apart from the names of the calls and of the types."""
    _need(NATIVE[2], NATIVE[3])

    def words(lines):
        return [
            (
                op,
                result,
                [
                    (
                        s,
                        m.replace("fmi3", "")
                        .replace("fmi2", "")
                        .replace("Float64", "Real")
                        .replace("Int32", "Integer"),
                    )
                    for s, m in messages
                ],
            )
            for op, result, messages in lines
        ]

    ops = REFUSAL_CASES[case]
    assert words(_transcript(NATIVE[3], ops)) == words(_transcript(NATIVE[2], ops))


#: A finite measured state where the law overflows: f_s (omega1^2 terms) and s are not finite
#: or huge, and (s - c) / w squared exceeds the largest double.
HUGE = (0.0, 0.2, 1e200, 0.0)


@pytest.mark.parametrize("edition", ["pythonfmu", "native-fmi2", "native-fmi3"])
def test_a_state_where_the_law_overflows_is_refused_with_the_weights_kept(edition):
    """Each edition, the built FMU through fmpy: at a finite state so large that the law's
    outputs are not finite, the outputs read NaN with the warning of
    ``controllers.law.PROBLEMS`` (the in-process controller's ControlDivergence, the same
    words), doStep is refused at status error (fmi2Error, fmi3Error: the project's
    refusal of a step without control output), nothing is committed (the next instant's
    outputs are the in-process controller's that never saw the state), and the instance
    steps on."""
    fmu = {"pythonfmu": PYTHONFMU, "native-fmi2": NATIVE[2], "native-fmi3": NATIVE[3]}[edition]
    _need(fmu)
    model, gains = PendulumParameters().model_estimate(0.15), ControllerGains()
    ctl = SlidingModeController(model, gains, Variant.SMC_ANN, dt=0.01)
    x1, x2 = (0.01, 0.02, -0.01, 0.03), (0.005, -0.01, 0.02, 0.0)
    ctl.step(x1)
    with pytest.raises(ControlDivergence) as refused:
        ctl.compute(HUGE)
    message = str(refused.value)
    assert message.startswith(
        "control law's output is not finite at the measured state "
        "(0.0, 0.2, 1e+200, 0.0): tau = nan"
    )
    expected = ctl.compute(x2)[:4]
    assert all(w != 0.0 for w in ctl.weights)  # the weights the refusal must keep
    raw = _Raw(fmu)
    try:
        assert raw.enter() == 0
        for name, value in parameter_values(Variant.SMC_ANN, gains, 0.0, 0.01, model).items():
            assert raw.set(name, value) == 0, name
        assert raw.exit() == 0 and raw.set_reals(INPUTS, x1) == 0 and raw.step(0.0, 0.01) == 0
        assert raw.set_reals(INPUTS, HUGE) == 0
        del raw.messages[:]
        status, out = raw.get(OUTPUTS)
        assert status == WARNING and all(math.isnan(v) for v in out)
        assert {m for _, m in raw.messages} == {message}
        del raw.messages[:]
        assert raw.step(0.01, 0.01) == ERROR
        assert raw.messages == [
            ("warning", message),
            (
                "error",
                "doStep refused: no control "
                "output at the current inputs (see the "
                "previous message)",
            ),
        ]
        assert all(math.isnan(v) for v in raw.get(OUTPUTS)[1])  # the outputs as they were
        assert raw.set_reals(INPUTS, x2) == 0
        assert raw.get(OUTPUTS) == (0, expected)
        assert raw.step(0.01, 0.01) == 0, raw.messages
    finally:
        raw.close()


# -- the misuse host under valgrind -----------------------------------------------------------

MISUSE = {
    2: ROOT / "tools" / "fmi_host" / "misuse_host.c",
    3: ROOT / "tools" / "fmi_host" / "misuse_host3.c",
}


def _misuse(fmu: Path, source: Path, folder: Path, valgrind: str | None):
    gcc = shutil.which("gcc")
    import fmpy

    exe = folder / source.stem
    build = subprocess.run(
        [
            gcc,
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-O2",
            "-I",
            str(Path(fmpy.__file__).parent / "c-code"),
            str(source),
            "-o",
            str(exe),
            "-ldl",
        ],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert build.returncode == 0, build.stderr
    unzipped = folder / fmu.parent.name / "fmu"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(unzipped)
    root = ET.parse(unzipped / "modelDescription.xml").getroot()
    fmi3 = root.get("fmiVersion").startswith("3.")
    variables = root.find("ModelVariables") if fmi3 else root.iter("ScalarVariable")
    vr = {v.get("name"): v.get("valueReference") for v in variables}
    token = root.get("instantiationToken" if fmi3 else "guid")
    command = [str(exe), str(unzipped), root.get("modelName"), token, vr["theta1"], vr["tau"]]
    if valgrind:
        command = [valgrind, "--error-exitcode=99", "--errors-for-leak-kinds=none", *command]
    return subprocess.run(
        command,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        env={"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"},
    )


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_misuse_hosts_sequences_on_the_native_controller_under_valgrind(fmi, tmp_path):
    _need(NATIVE[fmi], PYTHONFMU)
    valgrind = shutil.which("valgrind")
    if valgrind is None or shutil.which("gcc") is None:
        pytest.skip("valgrind and gcc are needed for the misuse sequence")
    native = _misuse(NATIVE[fmi], MISUSE[fmi], tmp_path, valgrind)
    assert native.returncode == 0, native.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in native.stderr, native.stderr[-3000:]
    assert native.stdout.count("\n") > 30
    if fmi == 2:  # the pythonfmu controller's transcript, call for call, message for message
        python = _misuse(PYTHONFMU, MISUSE[2], tmp_path, None)
        assert python.returncode == 0, python.stderr[-3000:]
        assert native.stdout == python.stdout
        fmu_lines = [line for line in native.stderr.splitlines() if line.startswith("[")]
        assert fmu_lines == [line for line in python.stderr.splitlines() if line.startswith("[")]


# -- a source-code FMU: fmpy compile gives the same bits -------------------------------------------


def test_fmpy_compile_of_the_native_controller_gives_the_same_bits(version, tmp_path):
    from fmpy.build import build_platform_binary

    if shutil.which("cmake") is None:
        pytest.skip("cmake is needed for fmpy's source-code build")
    folder = (tmp_path / "unzipped").resolve()
    with zipfile.ZipFile(NATIVE[version]) as z:
        z.extractall(folder)
    shutil.rmtree(folder / "binaries")
    build_platform_binary(str(folder))
    compiled = list((folder / "binaries").rglob("SmcAnnController.so"))
    assert len(compiled) == 1
    copy = tmp_path / "compiled.fmu"
    with zipfile.ZipFile(copy, "w") as z:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                z.write(path, path.relative_to(folder).as_posix())
    rng = random.Random(SEED)
    for case in range(3):
        variant, gains, model, period, ref, states = _random_case(rng, case)
        params = parameter_values(variant, gains, ref, period, model)
        assert _fmu_run(copy, params, period, states) == _fmu_run(
            NATIVE[version], params, period, states
        )


# -- one source: change a gain rule, both editions follow ----------------------------------------

#: The changed rule: kappa's margin, in controllers/law.py (kappa = zeta + delta + |d_hat|).
ORIGINAL = "kappa = g.zeta + g.delta + abs(d_hat)"
CHANGED = "kappa = g.zeta + 2.0 * g.delta + abs(d_hat)"


@pytest.mark.slow
def test_a_changed_gain_rule_changes_both_native_editions_alike(tmp_path):
    _need(NATIVE[2], NATIVE[3], PYTHONFMU)
    tree = tmp_path / "tree"
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
    for folder in ("fmu_src", "controllers"):
        shutil.copytree(ROOT / folder, tree / folder, ignore=ignore)
    law = tree / "controllers" / "law.py"
    text = law.read_text()
    assert text.count(ORIGINAL) == 1
    law.write_text(text.replace(ORIGINAL, CHANGED))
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
            "SmcAnnController.fmu",
            "--only",
            "native/SmcAnnController.fmu",
            "--only",
            "native/fmi3/SmcAnnController.fmu",
        ],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        cwd=ROOT,
        env=env,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    changed = {
        name: tmp_path / "build" / name
        for name in (
            "SmcAnnController.fmu",
            "native/SmcAnnController.fmu",
            "native/fmi3/SmcAnnController.fmu",
        )
    }
    rng = random.Random(SEED)
    variant, gains, model, period, ref, states = _random_case(rng, 2)  # smc-ann
    params = parameter_values(variant, gains, ref, period, model)
    runs = {
        fmu: _fmu_run(fmu, params, period, states)
        for fmu in (PYTHONFMU, NATIVE[2], NATIVE[3], *changed.values())
    }
    new = [runs[fmu] for fmu in changed.values()]
    assert new[0] == new[1] == new[2]
    assert runs[NATIVE[2]] == runs[NATIVE[3]] == runs[PYTHONFMU] != new[0]


# -- FMU state, the interfaces it offers, fmpy's validation ---------------------------------------


def test_an_fmu_state_restores_the_weights_and_the_held_outputs(version):
    """get/set and serialize/deserialize: the run after a restore is the run after the save,
    in the native and in the pythonfmu edition alike."""
    rng = random.Random(SEED)
    variant, gains, model, period, ref, states = _random_case(rng, 2)  # smc-ann
    params = parameter_values(variant, gains, ref, period, model)
    runs = {}
    for fmu in (NATIVE[version], PYTHONFMU):
        raw = _Raw(fmu)
        try:
            raw.enter()
            for name, value in params.items():
                raw.set(
                    name, int(value) if raw.types[name] in ("Integer", "Int32") else float(value)
                )
            assert raw.exit() == 0
            slave = raw.inst.slave

            def run(first: int, n: int, raw: _Raw = raw) -> list:
                rows = []
                for k in range(first, first + n):
                    raw.set_reals(INPUTS, states[k])
                    rows.append(raw.get(OUTPUTS))
                    assert raw.step(k * period, period) == 0
                return rows

            run(0, 10)
            if version == 3 and fmu != PYTHONFMU:
                saved = slave.getFMUState()
                after = run(10, 10)
                slave.setFMUState(saved)
                again = run(10, 10)
                blob = slave.serializeFMUState(saved)
                slave.setFMUState(slave.deserializeFMUState(blob))
                thrice = run(10, 10)
                slave.freeFMUState(saved)
            else:
                saved = slave.getFMUstate()
                after = run(10, 10)
                slave.setFMUstate(saved)
                again = run(10, 10)
                blob = slave.serializeFMUstate(saved)
                slave.setFMUstate(slave.deSerializeFMUstate(blob))
                thrice = run(10, 10)
                slave.freeFMUstate(saved)
            assert after == again == thrice
            runs[fmu] = after
        finally:
            raw.close()
    assert runs[NATIVE[version]] == runs[PYTHONFMU]


def test_the_native_controller_refuses_model_exchange(version, tmp_path):
    """It offers Co-Simulation only: instantiating it for Model Exchange is refused with a
    message, no instance."""
    import fmpy
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model

    folder = fmpy.extract(NATIVE[version], unzipdir=tmp_path / "x")
    md = fmpy.read_model_description(NATIVE[version])
    messages = []
    cls = FMU2Model if version == 2 else FMU3Model
    model = cls(
        guid=md.guid, unzipDirectory=folder, modelIdentifier="SmcAnnController", instanceName="me"
    )
    # fmpy raises a bare Exception when instantiate returns NULL; its text names the edition
    refused = "Failed to instantiate model" if version == 2 else "Failed to instantiate FMU"
    with pytest.raises(Exception, match=f"^{refused}$"):
        if version == 2:
            from fmpy.fmi2 import (
                calloc,
                fmi2CallbackAllocateMemoryTYPE,
                fmi2CallbackFreeMemoryTYPE,
                fmi2CallbackFunctions,
                fmi2CallbackLoggerTYPE,
                free,
            )

            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(
                lambda _e, _i, status, _c, message: messages.append((status, message))
            )
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            model.instantiate(callbacks=callbacks)
        else:
            model.instantiate(
                logMessage=lambda _e, status, _c, message: messages.append((status, message))
            )
    assert messages and messages[-1][0] == 3
    assert b"Co-Simulation only, not Model Exchange" in messages[-1][1]
    model.freeLibrary()


def test_fmpy_validates_the_native_controllers(version):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(NATIVE[version])) == []


@pytest.mark.parametrize("name, value", [("phi", 0.3), ("variant", 0), ("m2_hat", 1.0)])
def test_a_fixed_parameter_set_after_initialization_is_refused(version, name, value):
    """FMI forbids it: refused in every edition, with a message, and nothing changes; the
    pythonfmu FMI 2.0 controller answers as the native one, call for call."""
    calls = [
        ("enter",),
        ("exit",),
        ("set", "theta2", 0.1),
        ("get", "tau"),
        ("set", name, value),
        ("get", "tau"),
    ]
    lines = _transcript(NATIVE[version], calls)
    (_, _, _), (_, _, _), (_, _, _), (_, before, _), (_, status, messages), (_, after, _) = lines
    assert status == 3 and after == before
    assert messages == [("error", messages[0][1])]
    assert (
        f"{name} is a fixed parameter: it can be set before initialization ends" in messages[0][1]
    )
    if version == 2:
        _need(PYTHONFMU)
        assert _transcript(PYTHONFMU, calls) == lines
