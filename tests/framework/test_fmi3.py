"""Tests of the FMI 3.0 plant ``build/fmi3/FurutaPendulum.fmu`` (Co-Simulation and Model Exchange).

Oracles:

* the FMI 2.0 plant ``build/FurutaPendulum.fmu`` and ``furuta_model.advance``
  (Co-Simulation must equal both bit for bit);
* ``scipy.integrate.solve_ivp`` (DOP853, rtol = atol = 1e-12) on the
  equations of motion derived symbolically with sympy from the Lagrangian
  (``test_dynamics.lagrangian_oracle``), not on ``furuta_model.dynamics``:
  the reference for Model Exchange integrated by fmpy's CVode;
* the Richardson estimate of the RK4's truncation error (the model stepped
  at 5 ms and at 2.5 ms) for the difference Model Exchange - Co-Simulation;
* fmpy's validator and fmu-manipulation-toolbox's checker.

The comparisons that must show the FMU's own code run in a fresh Python
process (:func:`_clean_host`) that imports none of the project's modules:
pythonfmu3 runs an FMU in its host's ``sys.modules``, so there every project
module present was loaded by the FMU, and the worker checks that each is a
file extracted from it (with or without the build's per-build names).
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from furuta_fmi.units import UNIT_DEFINITIONS
from furuta_model import MAX_SUBSTEP, PendulumParameters, PendulumState, advance, parameter_names
from numpy.testing import assert_allclose, assert_array_equal

from cosim.fmu import Fmu3Instance, FmuError
from cosim.plant import FmuPlant

ROOT = Path(__file__).resolve().parents[2]
FMU3 = ROOT / "build" / "fmi3" / "FurutaPendulum.fmu"
STATES = PendulumState._fields

#: Seed of the random parameters, initial states and torque sequences.
SEED = 20261215
#: Random Co-Simulation cases and steps per case.
N_CASES, N_STEPS = 6, 150
#: Communication steps of the random cases [s]: 2, 3 and 7 substeps of 5 ms
#: (0.035 s is 7.000000000000001 substeps in binary floating point).
STEP_SIZES = (0.01, 0.0125, 0.035)

# CVode at rtol = atol = 1e-10 against DOP853 at 1e-12 over 2 s: measured max
# |ME - reference| / range 7.0e-9 to 9.7e-8 over the cases and outputs (CVode's
# global error; deterministic, so the thin margin of the worst case does not
# make the test flaky) -> the required 1e-7.
ME_RANGE_TOL = 1e-7
ME_RTOL = 1e-10
REF_TOL = 1e-12
# |CS - ME| over 2 s is the RK4's truncation error: measured ratios to the
# Richardson estimate 16/15 |x(5 ms) - x(2.5 ms)| of 0.946 to 0.973 per output
# -> [0.8, 1.25] (a wrong integrator or a wrong ME would leave the band).
RICHARDSON_BAND = (0.8, 1.25)


@pytest.fixture(scope="module")
def fmu3() -> Path:
    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu' (make test does it)")
    return FMU3


def _collecting_log():
    messages = []
    return messages, lambda _instance, status, _category, message: messages.append(
        (status, message)
    )


def _random_parameters(rng) -> PendulumParameters:
    return PendulumParameters(
        m2=rng.uniform(0.1, 1.5),
        l1=rng.uniform(0.02, 0.3),
        l2=rng.uniform(0.05, 0.4),
        I1=rng.uniform(5e-4, 1e-2),
        I2=rng.uniform(5e-4, 1e-2),
        c1=rng.uniform(0.0, 0.02),
        c2=rng.uniform(0.0, 0.02),
        g=rng.uniform(5.0, 15.0),
    )


def _start_values(p: PendulumParameters, x0) -> dict:
    return {
        **{n: getattr(p, n) for n in parameter_names()},
        **{f"{n}_0": float(v) for n, v in zip(STATES, x0)},
    }


# -- a fresh host that runs the FMUs' own code ---------------------------------

_WORKER = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    job = json.loads(Path(sys.argv[1]).read_text())
    import fmpy
    from fmpy import extract, read_model_description

    def project_modules():
        # The project's modules in this process: only the FMU can have loaded
        # them (their names may carry a per-build suffix).
        return {n: m.__file__ for n, m in sys.modules.items()
                if n.startswith("furuta_") and getattr(m, "__file__", None)}

    def own_modules(unzip):
        resources = str(Path(unzip) / "resources")
        found = project_modules()
        if not found or not all(f.startswith(resources) for f in found.values()):
            raise SystemExit(f"modules not from the FMU: {found}")

    def cs(job):
        md = read_model_description(job["fmu"])
        unzip = extract(job["fmu"])
        vr = {v.name: v.valueReference for v in md.modelVariables}
        three = md.fmiVersion.startswith("3")
        if three:
            from fmpy.fmi3 import FMU3Slave as Slave
        else:
            from fmpy.fmi2 import FMU2Slave as Slave
        s = Slave(guid=md.guid, unzipDirectory=unzip,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="p")
        s.instantiate()
        names, values = list(job["start"]), list(job["start"].values())
        if three:
            s.enterInitializationMode()
            s.setFloat64([vr[n] for n in names], values)
        else:
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.setReal([vr[n] for n in names], values)
        s.exitInitializationMode()
        own_modules(unzip)
        out_vr = [vr[n] for n in ("theta1", "theta2", "omega1", "omega2")]
        get = s.getFloat64 if three else s.getReal
        put = s.setFloat64 if three else s.setReal
        h = job["h"]
        rows = [get(out_vr)]
        for k, tau in enumerate(job["taus"]):
            put([vr["tau"]], [tau])
            s.doStep(k * h, h)
            rows.append(get(out_vr))
        s.terminate()
        s.freeInstance()
        return rows

    def me(job):
        from fmpy import simulate_fmu
        r = simulate_fmu(job["fmu"], fmi_type="ModelExchange", solver="CVode",
                         relative_tolerance=job["rtol"], stop_time=job["t_end"],
                         output_interval=job["dt"], start_values=job["start"],
                         output=["theta1", "theta2", "omega1", "omega2"])
        found = project_modules()  # simulate_fmu's extraction folder is gone by now
        if not found or any("/fmu_src/embedded/" in f for f in found.values()):
            raise SystemExit(f"modules not from the FMU: {found}")
        return [list(map(float, row)) for row in r.tolist()]

    print(json.dumps({"cs": cs, "me": me}[job["kind"]](job)))
""")


def _clean_host(tmp_path: Path, job: dict):
    """Run ``job`` in a fresh Python process (see the module docstring) and return its result."""
    worker = tmp_path / "fmu_worker.py"
    worker.write_text(_WORKER)
    spec = tmp_path / f"job-{len(list(tmp_path.glob('job-*')))}.json"
    spec.write_text(json.dumps(job))
    p = subprocess.run(
        [sys.executable, str(worker), str(spec)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr[-3000:] + p.stdout[-1000:]
    return json.loads(p.stdout.splitlines()[-1])


# -- the archive and its modelDescription --------------------------------------


def _root(fmu: Path):
    with zipfile.ZipFile(fmu) as z:
        return ElementTree.fromstring(z.read("modelDescription.xml"))


def test_model_description_has_both_interfaces_and_the_fmi2_variables(fmu3, plant_fmu):
    root = _root(fmu3)
    assert root.get("fmiVersion") == "3.0"
    assert root.find("CoSimulation").get("modelIdentifier") == "FurutaPendulum"
    assert root.find("ModelExchange").get("modelIdentifier") == "FurutaPendulum"
    assert root.find("ModelExchange").get("needsCompletedIntegratorStep") == "false"
    for part in ("CoSimulation", "ModelExchange"):
        assert root.find(part).get("canGetAndSetFMUState") == "true"
        assert root.find(part).get("canSerializeFMUState") == "true"
    v3 = {v.get("name"): v for v in root.find("ModelVariables")}
    v2 = {v.get("name"): v for v in _root(plant_fmu).iter("ScalarVariable")}
    # Same names, units, descriptions, causalities; plus time and the derivatives.
    assert set(v3) == set(v2) | {"time"} | {f"der({s})" for s in STATES}
    for name, var in v2.items():
        assert v3[name].tag == "Float64", name
        assert v3[name].get("unit") == var.find("Real").get("unit"), name
        assert v3[name].get("description") == var.get("description"), name
        assert v3[name].get("causality") == var.get("causality"), name
    assert v3["time"].get("causality") == "independent"
    defined = {u.get("name"): u.find("BaseUnit").attrib for u in root.iter("Unit")}
    for unit, exponents in defined.items():
        assert {k: int(v) for k, v in exponents.items()} == UNIT_DEFINITIONS[unit], unit
    assert {v.get("unit") for v in v3.values()} == set(defined)


def test_model_structure(fmu3):
    root = _root(fmu3)
    name = {v.get("valueReference"): v.get("name") for v in root.find("ModelVariables")}
    deps = {
        (u.tag, name[u.get("valueReference")]): sorted(
            name[d] for d in u.get("dependencies", "*").split() if d != "*"
        )
        for u in root.find("ModelStructure")
    }
    for s in STATES:
        assert deps[("Output", s)] == [s]  # a state: no feedthrough of tau
        assert deps[("InitialUnknown", s)] == [f"{s}_0"]
        assert ("InitialUnknown", f"der({s})") in deps
    assert deps[("ContinuousStateDerivative", "der(theta1)")] == ["omega1"]
    assert deps[("ContinuousStateDerivative", "der(theta2)")] == ["omega2"]
    for s in ("omega1", "omega2"):
        assert deps[("ContinuousStateDerivative", f"der({s})")] == sorted(
            ["theta2", "omega1", "omega2", "tau"]
        )
    assert root.find("ModelStructure/EventIndicator") is None
    v = {x.get("name"): x for x in root.find("ModelVariables")}
    for s in STATES:
        assert name[v[f"der({s})"].get("derivative")] == s


def test_fmpy_validate_reports_no_problems(fmu3):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu3)) == []


def test_fmutool_check_reports_nothing(fmu3):
    fmutool = shutil.which("fmutool", path=str(Path(sys.executable).parent))
    if fmutool is None:
        pytest.skip("fmutool (fmu-manipulation-toolbox) is not installed")
    p = subprocess.run(
        [fmutool, "-input", str(fmu3), "-check"], capture_output=True, text=True, timeout=120
    )
    text = p.stdout + p.stderr
    assert p.returncode == 0, text
    assert "compliant with FMI-3.0" in text
    assert "No semantic error" in text
    problems = [
        line
        for line in text.splitlines()
        if line.split("|")[0].strip() in ("WARNING", "ERROR", "CRITICAL")
    ]
    assert problems == [], text


def test_rebuild_gives_the_same_instantiation_token(fmu3, tmp_path):
    subprocess.run(
        [
            sys.executable,
            "-m",
            "fmu_src.packaging.build",
            "--dest",
            str(tmp_path),
            "--only",
            "fmi3/FurutaPendulum.fmu",
        ],
        check=True,
        capture_output=True,
        cwd=ROOT,
        timeout=300,
    )
    assert _root(tmp_path / "fmi3" / "FurutaPendulum.fmu").get("instantiationToken") == _root(
        fmu3
    ).get("instantiationToken")
    assert [p.name for p in tmp_path.iterdir()] == ["fmi3"]  # no leftovers
    assert [p.name for p in (tmp_path / "fmi3").iterdir()] == ["FurutaPendulum.fmu"]


# -- Co-Simulation: the FMI 2 plant bit for bit ---------------------------------


def test_co_simulation_equals_the_fmi2_plant_bit_for_bit(fmu3, plant_fmu, tmp_path):
    rng = np.random.default_rng(SEED)
    for case in range(N_CASES):
        p = _random_parameters(rng)
        x0 = (rng.uniform(-1, 1), rng.uniform(-0.6, 0.6), rng.uniform(-2, 2), rng.uniform(-2, 2))
        h = STEP_SIZES[case % len(STEP_SIZES)]
        taus = rng.uniform(-0.3, 0.3, N_STEPS).tolist()
        job = {"kind": "cs", "start": _start_values(p, x0), "h": h, "taus": taus}
        three = _clean_host(tmp_path, {**job, "fmu": str(fmu3)})
        two = _clean_host(tmp_path, {**job, "fmu": str(plant_fmu)})
        assert_array_equal(np.array(three), np.array(two), err_msg=f"case {case}")
        x, expected = tuple(x0), [tuple(x0)]
        for tau in taus:
            x = advance(x, tau, p, h)
            expected.append(x)
        assert_array_equal(np.array(three), np.array(expected), err_msg=f"case {case}")


# -- Model Exchange against an independent solution -----------------------------


def _reference(p: PendulumParameters, x0, tau: float, t_eval):
    """DOP853 on the sympy-derived equations of motion, tau held constant."""
    from scipy.integrate import solve_ivp
    from test_dynamics import lagrangian_oracle

    acc = lagrangian_oracle()["acc"]
    params = (p.m2, p.l1, p.l2, p.I1, p.I2, p.c1, p.c2, p.g)

    def rhs(_t, x):
        return [x[2], x[3], *acc(*x, tau, *params)]

    sol = solve_ivp(
        rhs, (t_eval[0], t_eval[-1]), x0, method="DOP853", t_eval=t_eval, rtol=REF_TOL, atol=REF_TOL
    )
    assert sol.success, sol.message
    return sol.y.T


ME_CASES = [  # (parameters, initial state, tau): paper values, damped and strong gravity
    (PendulumParameters(), (0.0, 0.3, 0.0, 0.0), 0.02),
    (PendulumParameters(m2=1.2, l2=0.35, c1=0.02, c2=0.01), (0.5, -0.8, 1.0, -2.0), -0.1),
    (PendulumParameters(g=15.0, I1=0.008, l1=0.2), (-1.0, 2.5, -3.0, 1.5), 0.0),
]


@pytest.mark.slow
@pytest.mark.parametrize("p,x0,tau", ME_CASES)
def test_model_exchange_matches_an_independent_solution(fmu3, tmp_path, p, x0, tau):
    t_end, dt = 2.0, 0.01
    rows = np.array(
        _clean_host(
            tmp_path,
            {
                "kind": "me",
                "fmu": str(fmu3),
                "rtol": ME_RTOL,
                "t_end": t_end,
                "dt": dt,
                "start": {**_start_values(p, x0), "tau": tau},
            },
        )
    )
    t = rows[:, 0]
    assert_allclose(t, np.arange(len(t)) * dt, atol=1e-12)
    assert t[-1] == pytest.approx(t_end)
    ref = _reference(p, x0, tau, t)
    for j, name in enumerate(STATES):
        span = np.ptp(ref[:, j])
        assert_allclose(rows[:, 1 + j], ref[:, j], rtol=0, atol=ME_RANGE_TOL * span, err_msg=name)


@pytest.mark.slow
def test_model_exchange_differs_from_co_simulation_by_the_rk4_error(fmu3, tmp_path):
    p, x0, tau = PendulumParameters(), (0.0, 0.3, 0.0, 0.0), 0.02
    h, n = 0.01, 200
    start = _start_values(p, x0)
    cs = np.array(
        _clean_host(
            tmp_path, {"kind": "cs", "fmu": str(fmu3), "start": start, "h": h, "taus": [tau] * n}
        )
    )
    me = np.array(
        _clean_host(
            tmp_path,
            {
                "kind": "me",
                "fmu": str(fmu3),
                "rtol": ME_RTOL,
                "t_end": n * h,
                "dt": h,
                "start": {**start, "tau": tau},
            },
        )
    )[:, 1:]
    fine, coarse = [tuple(x0)], [tuple(x0)]
    for _ in range(n):
        coarse.append(advance(coarse[-1], tau, p, h))
        fine.append(advance(fine[-1], tau, p, h, max_substep=MAX_SUBSTEP / 2))
    estimate = 16.0 / 15.0 * np.abs(np.array(coarse) - np.array(fine)).max(axis=0)
    ratio = np.abs(cs - me).max(axis=0) / estimate
    assert np.all((RICHARDSON_BAND[0] <= ratio) & (ratio <= RICHARDSON_BAND[1])), ratio


# -- FMU state, reset -----------------------------------------------------------


def _cs_instance(fmu3, log=None, **start):
    inst = Fmu3Instance(fmu3, "plant3", log=log or (lambda *a: None))
    values = _start_values(PendulumParameters(), (0.0, 0.2, 0.0, 0.0))
    values.update(start)
    inst.initialize(values)
    return inst


def _run(inst, k0, taus, h=0.01):
    out, tau_port, rows = inst.port(list(STATES)), inst.port(["tau"]), []
    for k, tau in enumerate(taus, start=k0):
        tau_port.set((tau,))
        assert inst.do_step(k * h, h)
        rows.append(out.get())
    return rows


def test_get_set_and_serialized_state_replay_bit_for_bit(fmu3):
    taus = np.random.default_rng(SEED + 1).uniform(-0.2, 0.2, 60).tolist()
    with _cs_instance(fmu3) as inst, _cs_instance(fmu3) as fresh:
        s = inst.slave
        _run(inst, 0, taus[:20])
        state = s.getFMUState()
        serialized = s.serializeFMUState(state)
        first = _run(inst, 20, taus[20:])
        s.setFMUState(state)  # rollback: the time check accepts t = 0.2 s again
        assert _run(inst, 20, taus[20:]) == first
        s.freeFMUState(state)
        restored = fresh.slave.deserializeFMUState(serialized)
        fresh.slave.setFMUState(restored)
        assert _run(fresh, 20, taus[20:]) == first
        fresh.slave.freeFMUState(restored)


def test_reset_and_new_initialization_repeat_the_first_run(fmu3):
    taus = [0.05 * math.sin(k / 7) for k in range(50)]
    with _cs_instance(fmu3) as inst:
        first = _run(inst, 0, taus)
        inst.reset()
        inst.initialize(_start_values(PendulumParameters(), (0.0, 0.2, 0.0, 0.0)))
        assert _run(inst, 0, taus) == first


# -- refusals -------------------------------------------------------------------


@pytest.mark.parametrize(
    "name,value,named",
    [
        ("m2", 0.0, "m2"),
        ("l2", -0.1, "l2"),
        ("c1", -1e-3, "c1"),
        ("g", math.nan, "g"),
        ("theta2_0", math.inf, "initial state theta2"),
    ],
)
def test_invalid_setup_refused_at_initialization_and_every_step(fmu3, name, value, named):
    messages, log = _collecting_log()
    inst = Fmu3Instance(fmu3, "plant3", log=log)
    try:
        with pytest.raises(FmuError, match=named):
            inst.initialize({name: value})
        with pytest.raises(FmuError, match=named):
            inst.do_step(0.0, 0.01)
    finally:
        inst.close()
    assert any(status == "error" and named in msg for status, msg in messages), messages


@pytest.mark.parametrize(
    "t,h,tau,expected",
    [
        (0.0, 0.0, 0.0, "step size"),
        (0.0, math.nan, 0.0, "step size"),
        (0.0, 1e300, 0.0, "internal steps"),
        (0.0, 0.01, math.nan, "tau"),
    ],
)
def test_bad_step_refused_with_message(fmu3, t, h, tau, expected):
    messages, log = _collecting_log()
    with _cs_instance(fmu3, log) as inst:
        inst.port(["tau"]).set((tau,))
        with pytest.raises(FmuError, match=expected):
            inst.do_step(t, h)
    assert any(status == "error" and expected in msg for status, msg in messages)


def test_steps_must_be_contiguous_after_the_first(fmu3):
    """pythonfmu3 does not pass the start time on: the first doStep sets it."""
    with _cs_instance(fmu3) as inst:
        assert inst.do_step(5.0, 0.01)
        assert inst.do_step(5.01, 0.01)
        with pytest.raises(FmuError, match="currentCommunicationPoint"):
            inst.do_step(6.0, 0.01)


def test_non_finite_state_discards_the_step(fmu3):
    messages, log = _collecting_log()
    with _cs_instance(fmu3, log) as inst:
        before = inst.port(list(STATES)).get()
        inst.port(["tau"]).set((1e300,))
        assert inst.do_step(0.0, 0.01) is False
        assert inst.port(list(STATES)).get() == before
    assert any(status == "discard" and "non-finite" in msg for status, msg in messages)


def test_forbidden_access_refused_with_a_message(fmu3):
    """Calls on which pythonfmu3 would raise (and so corrupt the host) are refused."""
    from fmpy.fmi3 import fmi3Float64, fmi3Int32, fmi3ValueReference

    messages, log = _collecting_log()
    with _cs_instance(fmu3, log) as inst:
        dll, c = inst.dll, inst.component
        vr = (fmi3ValueReference * 1)(999)
        value = (fmi3Float64 * 1)(1.0)
        # pythonfmu3 returns OK after a logged refusal; the loader returns fmi3Error (3).
        assert dll.fmi3GetFloat64(c, vr, 1, value, 1) == 3
        assert math.isnan(value[0])
        for name in ("theta1", "time", "der(omega1)", "m2"):  # output, independent, local, fixed
            vr[0] = inst.vr[name]
            assert dll.fmi3SetFloat64(c, vr, 1, (fmi3Float64 * 1)(7.0), 1) == 3
            assert messages[-1][0] == "error" and name in messages[-1][1], messages[-1]
        integer = (fmi3Int32 * 1)()
        assert dll.fmi3GetInt32(c, vr, 1, integer, 1) == 3
        assert "Float64 variables only" in messages[-1][1]
        assert inst.slave.getFloat64([inst.vr["m2"]]) == [PendulumParameters().m2]


def test_host_survives_many_refusals(fmu3, tmp_path):
    """pythonfmu3 releases the slave's objects twice after a Python exception
    (a host crashed with SIGSEGV after a few in a probe); refusals never raise."""
    script = tmp_path / "refusals.py"
    script.write_text(
        textwrap.dedent(f"""
        import gc, math
        from cosim.fmu import Fmu3Instance, FmuError
        from fmpy.fmi1 import FMICallException
        quiet = lambda *args: None
        for _ in range(60):
            with Fmu3Instance({str(fmu3)!r}, "p", log=quiet) as inst:
                try:
                    inst.initialize({{"m2": -1.0}})
                except FmuError:
                    pass
                for t, h in ((0.0, 0.0), (1.0, 0.01)):
                    try:
                        inst.do_step(t, h)
                    except FmuError:
                        pass
                try:
                    inst.slave.getFloat64([12345])
                except FMICallException:
                    pass
            with Fmu3Instance({str(fmu3)!r}, "m", log=quiet,
                              interface="model-exchange") as me:
                me.initialize({{"tau": math.nan}})
                try:
                    me.slave.getContinuousStateDerivatives((__import__("ctypes").c_double * 4)(), 4)
                except FMICallException:
                    pass
            gc.collect()
        print("survived")
    """)
    )
    p = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=ROOT
    )
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip() == "survived"


def test_model_exchange_refuses_non_finite_input_with_nan_derivatives(fmu3):
    import ctypes

    messages, log = _collecting_log()
    with Fmu3Instance(fmu3, "m", log=log, interface="model-exchange") as me:
        me.initialize({"tau": math.nan})
        der = (ctypes.c_double * 4)()
        f = me.dll.fmi3GetContinuousStateDerivatives
        f.restype = ctypes.c_int
        assert f(me.component, der, 4) == 3  # refused (the loader's honest status)
        assert all(math.isnan(d) for d in der)
    assert messages[-1][0] == "error" and "tau" in messages[-1][1]


# -- the master ------------------------------------------------------------------


def test_fmu_plant_reads_the_fmi_version(fmu3, plant_fmu):
    with FmuPlant(fmu3) as three, FmuPlant(plant_fmu) as two:
        for plant in (three, two):
            plant.initialize(PendulumParameters(), PendulumState(0, 0.2, 0, 0))
            assert plant.do_step(0.0, 0.01, 0.1)
        assert three.outputs() == two.outputs()
    with pytest.raises(FmuError, match="cannot read"):
        FmuPlant(Path(__file__))


def _cli(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "cosim", "run", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
    )


@pytest.mark.slow
def test_cli_run_through_fmi3_writes_the_fmi2_csv_bytes(fmu3, plant_fmu, tmp_path):
    for fmu, out in ((fmu3, "three.csv"), (plant_fmu, "two.csv")):
        p = _cli(
            "--preset",
            "demo",
            "--controller",
            "smc-ann",
            "--fmu",
            str(fmu),
            "--out",
            str(tmp_path / out),
            cwd=ROOT,
        )
        assert p.returncode == 0, p.stderr
    assert (tmp_path / "three.csv").read_bytes() == (tmp_path / "two.csv").read_bytes()


@pytest.mark.slow
def test_cli_model_exchange_run_is_close_to_co_simulation(fmu3, tmp_path):
    import pandas as pd

    for interface, out in (("co-simulation", "cs.csv"), ("model-exchange", "me.csv")):
        p = _cli(
            "--preset",
            "demo",
            "--t-end",
            "3",
            "--fmu",
            str(fmu3),
            "--interface",
            interface,
            "--out",
            str(tmp_path / out),
            cwd=ROOT,
        )
        assert p.returncode == 0, p.stderr
    cs, me = pd.read_csv(tmp_path / "cs.csv"), pd.read_csv(tmp_path / "me.csv")
    assert_array_equal(cs["time"], me["time"])
    diff = (cs[list(STATES)] - me[list(STATES)]).abs().max()
    # The demo's RK4 error over 10 s (README): 6.1e-6 rad (theta1), 5.5e-5 rad/s (omega1);
    # a difference of zero would mean the ME path is not in use.
    assert (diff > 0).all() and (diff < 1e-3).all(), diff


@pytest.mark.parametrize(
    "args,expected",
    [
        (("--interface", "model-exchange", "--fmu", "PLANT"), "no Model Exchange interface"),
        (("--rtol", "1e-8"), "rtol applies to the model-exchange interface only"),
        (
            ("--interface", "model-exchange", "--backend", "python"),
            "the model-exchange interface needs the fmu backend",
        ),
    ],
)
def test_cli_interface_usage_errors(args, expected, tmp_path, plant_fmu):
    args = [str(plant_fmu) if a == "PLANT" else a for a in args]  # FMI 2.0 CS only
    p = _cli(*args, "--out", str(tmp_path / "x.csv"), cwd=ROOT)
    assert p.returncode == 2 and expected in p.stderr, p.stderr
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.slow
def test_sweep_accepts_the_fmi3_plant(fmu3, plant_fmu, tmp_path):
    for fmu, out in ((fmu3, "three.csv"), (plant_fmu, "two.csv")):
        p = subprocess.run(
            [
                sys.executable,
                "-m",
                "cosim",
                "sweep",
                "--grid",
                "theta2_0=0.1,0.2",
                "--controllers",
                "smc-sat",
                "--workers",
                "0",
                "--t-end",
                "1",
                "--no-progress",
                "--fmu",
                str(fmu),
                "--out",
                str(tmp_path / out),
            ],
            capture_output=True,
            text=True,
            timeout=300,
            cwd=ROOT,
        )
        assert p.returncode == 0, p.stderr
    assert (tmp_path / "three.csv").read_bytes() == (tmp_path / "two.csv").read_bytes()


# -- another importer: ecos (ecospy), FMI 3.0 Co-Simulation ----------------------

_ECOS_WORKER = textwrap.dedent("""
    import json, sys
    from ecospy import EcosSimulation, EcosSimulationStructure
    job = json.loads(open(sys.argv[1]).read())
    ss = EcosSimulationStructure()
    ss.add_model("plant", job["fmu"])
    ss.add_parameter_set("init", {f"plant::{k}": v for k, v in job["start"].items()})
    names = ("theta1", "theta2", "omega1", "omega2")
    with EcosSimulation(structure=ss, step_size=job["h"]) as sim:
        sim.init(parameter_set="init")
        rows = [[sim.get_real(f"plant::{n}") for n in names]]
        for tau in job["taus"]:
            sim.set_real("plant::tau", tau)
            sim.step(1)
            rows.append([sim.get_real(f"plant::{n}") for n in names])
        sim.terminate()
    open(sys.argv[2], "w").write(json.dumps(rows))  # ecos prints on stdout itself
""")


def test_ecos_runs_the_fmi3_co_simulation_like_the_model(fmu3, tmp_path):
    """ecos's C API (libecosc.so, driven by ecospy in a fresh Python process) imports
    FMI 3.0 Co-Simulation: a Python host, so pythonfmu3's binary finds libpython."""
    from test_ecos import _wheel_file  # skips when ecospy or tbb is not installed

    _wheel_file("ecospy", "libecosc.so")
    env = {
        "PATH": "/usr/bin:/bin",
        "LD_LIBRARY_PATH": str(_wheel_file("tbb", "libtbb.so.12").parent),
    }
    rng = np.random.default_rng(SEED + 2)
    p, x0, h = _random_parameters(rng), (0.1, 0.3, -0.5, 0.2), 0.01
    taus = rng.uniform(-0.2, 0.2, 100).tolist()
    worker, spec = tmp_path / "ecos_worker.py", tmp_path / "ecos_job.json"
    worker.write_text(_ECOS_WORKER)
    spec.write_text(
        json.dumps({"fmu": str(fmu3), "start": _start_values(p, x0), "h": h, "taus": taus})
    )
    result = tmp_path / "ecos_result.json"
    run = subprocess.run(
        [sys.executable, str(worker), str(spec), str(result)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
        env=env,
    )
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-3000:]
    x, expected = tuple(x0), [tuple(x0)]
    for tau in taus:
        x = advance(x, tau, p, h)
        expected.append(x)
    assert_array_equal(np.array(json.loads(result.read_text())), np.array(expected))


def test_ecos_command_line_runs_the_fmi3_plant_with_no_set_up(fmu3, tmp_path):
    """A native host: ``ecos simulate`` in a clean environment (no LD_PRELOAD, no
    PYTHONHOME) loads the FMI 3.0 binary through its native loader."""
    from fmpy import simulate_fmu
    from test_ecos import ECOS_CSV_ATOL, _read_ecos_csv, _run_ecos, _wheel_file

    exe = _wheel_file("ecospy", "ecos", parent="Scripts")
    tbb = _wheel_file("tbb", "libtbb.so.12").parent
    _run_ecos(exe, tbb, tmp_path, "--path", str(fmu3), "--stopTime", "1", "--stepSize", "0.01")
    ecos = _read_ecos_csv(tmp_path / "FurutaPendulum.csv")
    ref = simulate_fmu(str(fmu3), fmi_type="CoSimulation", stop_time=1.0, output_interval=0.01)
    k = np.rint(ecos["time"].to_numpy() / 0.01).astype(int)
    assert len(k) >= 100 and np.array_equal(k, np.arange(len(k)))
    for name in STATES:
        assert_allclose(
            ecos[f"instance::{name}"], ref[name][k], rtol=0, atol=ECOS_CSV_ATOL, err_msg=name
        )
