"""The controller FMU and the closed loop as a system of FMUs (SSP, OSP, libcosim).

Oracles: the Python controller (controllers/) run by the Python master, for
the controller FMU and the Gauss-Seidel system run; libcosim, the Open
Simulation Platform's engine, for the Jacobi coupling; fmpy's SSP reader
with schema validation for the SSD; both offline FMU checkers.

The system master (``cosim.system``) on the divergence paths of the README:
a run of the plant FMU and the controller FMU diverges like the
Python-controller run: at the first t_k with |theta2| > pi/2 (the paper
preset), at t_(k+1) after a step the plant discards (the overflow scenario of
``tests/cosim/test_divergence.py``), or where the controller FMU's outputs are not
finite (M_s = 0: it says so and outputs NaN).  The oracle is the Gauss-Seidel
Python master of the same scenario (``cosim.simulate``), which the
README says the system run equals.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import zipfile
from dataclasses import replace
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from contract import SMC_COLUMNS as COLUMNS
from numpy.testing import assert_allclose

from cosim.api import simulate
from cosim.config import make_scenario
from cosim.fmu import FmuError, FmuInstance
from cosim.system import (
    SystemFileError,
    build_system_files,
    closed_loop_system,
    read_ssp,
    run_ssp,
    run_system,
)

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build"
CONTROLLER_FMU = BUILD / "SmcAnnController.fmu"
SSP = BUILD / "FurutaClosedLoop.ssp"
OSP = BUILD / "FurutaClosedLoop" / "OspSystemStructure.xml"
# Same code in the same interpreter: the FMU and the Python controller agree to
# the last bit; 1e-12 is the bound.
SAME_CODE_RTOL = 1e-12
# libcosim hands the FMUs step sizes a few ulp off 0.01 s (time kept in integer
# nanoseconds); over 1000 closed-loop steps the states drift apart by ~4e-14
# (measured 3.9e-14).  1e-9 is the bound.
LIBCOSIM_ATOL = 1e-9
INPUTS = ("theta1", "theta2", "omega1", "omega2")
OUTPUTS = ("tau", "s", "d_hat", "kappa")


@pytest.fixture(scope="module")
def built():
    for path in (CONTROLLER_FMU, SSP, OSP):
        if not path.is_file():
            pytest.skip(f"{path} not built: run 'make fmu'")


def _controller_parameters(scenario) -> dict:
    return closed_loop_system(scenario).component("controller").parameters


# -- the controller FMU alone -----------------------------------------------------


def test_controller_fmu_passes_both_checkers(built):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(CONTROLLER_FMU)) == []
    fmutool = shutil.which("fmutool", path=str(Path(sys.executable).parent))
    if fmutool is None:
        pytest.skip("fmutool (fmu-manipulation-toolbox) is not installed")
    p = subprocess.run(
        [fmutool, "-input", str(CONTROLLER_FMU), "-check"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0 and "No semantic error" in p.stdout + p.stderr, p.stderr


def test_controller_model_description(built):
    with zipfile.ZipFile(CONTROLLER_FMU) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    variables = {v.get("name"): v for v in root.iter("ScalarVariable")}
    names = list(variables)
    assert variables["variant"].find("Integer").get("start") == "2"
    assert float(variables["lambda_u"].find("Real").get("start")) == 3.0  # demo gains
    assert float(variables["m2_hat"].find("Real").get("start")) == 0.494 * 1.15
    assert float(variables["g_hat"].find("Real").get("start")) == 9.81
    for v in root.iter("ScalarVariable"):
        assert v.get("description"), v.get("name")
        real = v.find("Real")
        assert real is None or real.get("unit"), v.get("name")
    outputs = {
        names[int(u.get("index")) - 1]: sorted(
            names[int(d) - 1] for d in u.get("dependencies").split()
        )
        for u in root.find("ModelStructure/Outputs")
    }
    assert outputs == {o: sorted(INPUTS) for o in OUTPUTS}  # direct feedthrough
    assert variables["tau"].find("Real").get("unit") == "N.m"


@pytest.mark.parametrize("variant", ["smc-sgn", "smc-sat", "smc-ann"])
def test_controller_fmu_fed_the_plant_states_gives_the_python_torques(built, variant):
    scenario = make_scenario("demo", controller=variant)
    reference = simulate(scenario, backend="python").frame
    got = []
    with FmuInstance(CONTROLLER_FMU, "controller") as fmu:
        fmu.initialize(_controller_parameters(scenario))
        inputs, outputs = fmu.port(INPUTS), fmu.port(OUTPUTS)
        for k, row in enumerate(reference[list(INPUTS)].itertuples(index=False)):
            inputs.set(row)
            got.append(outputs.get())
            assert fmu.do_step(k * scenario.step, scenario.step)
    assert_allclose(np.array(got), reference[list(OUTPUTS)].to_numpy(), rtol=SAME_CODE_RTOL, atol=0)


def test_controller_outputs_hold_after_do_step_until_inputs_change(built):
    scenario = make_scenario("demo")
    with FmuInstance(CONTROLLER_FMU, "controller") as fmu:
        fmu.initialize(_controller_parameters(scenario))
        inputs, outputs = fmu.port(INPUTS), fmu.port(OUTPUTS)
        inputs.set((0.0, 0.2, 0.0, 0.0))
        at_t0 = outputs.get()
        assert fmu.do_step(0.0, 0.01)
        assert outputs.get() == at_t0  # sampled-data: held over the step
        inputs.set((0.0, 0.2, 0.0, 0.0))  # same state, adapted weights
        assert outputs.get() != at_t0


@pytest.mark.parametrize(
    "t,h,expected",
    [
        (0.0, 0.02, "sampling period"),
        (0.0, 0.005, "sampling period"),
        (0.5, 0.01, "currentCommunicationPoint"),
    ],
)
def test_controller_refuses_a_step_other_than_its_period(built, t, h, expected):
    messages = []
    with FmuInstance(CONTROLLER_FMU, "controller", log=lambda *a: messages.append(a)) as fmu:
        fmu.initialize(_controller_parameters(make_scenario("demo")))
        with pytest.raises(FmuError, match=expected):
            fmu.do_step(t, h)
    assert any(status == "error" and expected in msg for _, status, _, msg in messages)


@pytest.mark.parametrize(
    "name,value,expected",
    [
        ("variant", 7, "variant"),
        ("phi", 0.0, "phi"),
        ("m2_hat", -1.0, "m2"),
        ("sample_period", 0.0, "dt"),
    ],
)
def test_controller_refuses_invalid_parameters(built, name, value, expected):
    with FmuInstance(CONTROLLER_FMU, "controller", log=lambda *a: None) as fmu:
        with pytest.raises(FmuError, match=expected):
            fmu.initialize({name: value})
        with pytest.raises(FmuError, match="initialization refused"):
            fmu.do_step(0.0, 0.01)


def test_controller_state_rollback_is_bit_for_bit(built):
    scenario = make_scenario("demo")
    states = simulate(scenario, backend="python").frame[list(INPUTS)].to_numpy()
    with FmuInstance(CONTROLLER_FMU, "controller") as fmu:
        fmu.initialize(_controller_parameters(scenario))
        inputs, outputs = fmu.port(INPUTS), fmu.port(OUTPUTS)

        def run(k0, k1):
            out = []
            for k in range(k0, k1):
                inputs.set(states[k])
                out.append(outputs.get())
                assert fmu.do_step(k * 0.01, 0.01)
            return out

        run(0, 30)
        saved = fmu.slave.getFMUstate()
        first = run(30, 60)
        fmu.slave.setFMUstate(saved)
        fmu.slave.freeFMUstate(saved)
        assert run(30, 60) == first


# -- the system files -----------------------------------------------------------------


def test_ssd_is_valid_ssp_1_0(built):
    """fmpy reads the SSD with validation against the SSP 1.0 schema."""
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(SSP), validate=True)
    assert ssd.system.name == "FurutaClosedLoop"
    assert sorted(c.name for c in ssd.system.elements) == ["controller", "plant"]
    assert len(ssd.system.connections) == 5


def test_ssp_and_osp_say_the_same(built, tmp_path):
    desc = read_ssp(SSP, tmp_path)
    assert desc == closed_loop_system(make_scenario("demo"))
    root = ElementTree.parse(OSP).getroot()
    ns = {"o": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
    assert float(root.find("o:BaseStepSize", ns).text) == 0.01
    pairs = sorted(
        (tuple((v.get("simulator"), v.get("name")) for v in c))
        for c in root.iterfind("o:Connections/o:VariableConnection", ns)
    )
    assert pairs == sorted((c.start, c.end) for c in desc.connections)
    for sim in root.iterfind("o:Simulators/o:Simulator", ns):
        values = {
            iv.get("variable"): float(next(iter(iv)).get("value"))
            for iv in sim.iterfind("o:InitialValues/o:InitialValue", ns)
        }
        assert values == {
            k: float(v) for k, v in desc.component(sim.get("name")).parameters.items()
        }


def test_system_files_come_from_one_description(built, tmp_path):
    """Another scenario gives other parameter values in both files, consistently."""
    scenario = make_scenario("demo", theta2_0=-0.1, controller="smc-sat", t_end=2.0)
    ssp, osp = build_system_files(scenario, BUILD, tmp_path)
    desc = read_ssp(ssp, tmp_path / "x")
    assert desc.component("plant").parameters["theta2_0"] == -0.1
    assert desc.component("controller").parameters["variant"] == 1
    assert desc.stop_time == 2.0
    assert '<InitialValue variable="theta2_0">' in osp.read_text()


# -- running the system --------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    "overrides", [{}, {"controller": "smc-sat", "theta2_0": -0.15, "theta1_ref": 0.1, "t_end": 5.0}]
)
def test_gauss_seidel_system_run_equals_the_python_controller(built, tmp_path, overrides):
    scenario = make_scenario("demo", **overrides)
    ssp, _ = build_system_files(scenario, BUILD, tmp_path)
    got = run_ssp(ssp).frame
    expected = simulate(scenario, backend="python").frame
    assert list(got.columns) == list(COLUMNS)
    assert_allclose(got.to_numpy(), expected.to_numpy(), rtol=SAME_CODE_RTOL, atol=0)


def _libcosim_run(source: Path, n: int):
    """Plant states and applied torque after each of n steps of libcosim."""
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    if source.suffix == ".ssp":
        execution = CosimExecution.from_ssp_file(str(source), step_size=10_000_000)
    else:
        execution = CosimExecution.from_osp_config_file(str(source.parent))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = {i.name.decode(): i.index for i in execution.slave_infos()}
    vr = {v.name.decode(): v.reference for v in execution.slave_variables(index["plant"])}
    rows = []
    for _ in range(n):
        assert execution.step()
        rows.append(
            observer.last_real_values(index["plant"], [vr[name] for name in (*INPUTS, "tau")])
        )
    return np.array(rows)


@pytest.mark.slow
@pytest.mark.parametrize("source", [OSP, SSP], ids=["osp", "ssp"])
def test_jacobi_coupling_reproduces_libcosim(built, source):
    n = 1000
    lib = _libcosim_run(source, n)
    ours = run_ssp(SSP, coupling="jacobi").frame.to_numpy()
    # libcosim's row i is after step i: the states at t_{i+1} and the torque
    # applied over [t_i, t_{i+1}], which is our logged tau of row i.
    assert_allclose(lib[:, :4], ours[1 : n + 1, 1:5], rtol=0, atol=LIBCOSIM_ATOL)
    assert_allclose(lib[:, 4], ours[:n, 5], rtol=0, atol=LIBCOSIM_ATOL)
    # and the Jacobi loop is really another one than Gauss-Seidel (a one-step delay)
    gs = run_ssp(SSP).frame.to_numpy()
    assert np.max(np.abs(gs[1 : n + 1, 1:5] - lib[:, :4])) > 1e-3


@pytest.mark.slow
def test_libcosim_closed_loop_stabilises_the_demo(built):
    lib = _libcosim_run(OSP, 1000)
    last_second = np.abs(lib[-100:, 1])
    assert np.all(last_second < np.radians(1.0))
    assert abs(lib[-1, 0]) < 1e-3  # and the base back at its set-point 0


def test_run_system_rejects_an_unknown_coupling(built, tmp_path):
    from cosim.system import SystemFileError

    with pytest.raises(SystemFileError, match="coupling"):
        run_system(read_ssp(SSP, tmp_path), tmp_path / "resources", coupling="newton")


def test_cli_runs_the_system(built, tmp_path):
    out = tmp_path / "sys.csv"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim",
            "system",
            str(SSP),
            "--coupling",
            "jacobi",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert out.read_text().splitlines()[0] == ",".join(f'"{c}"' for c in COLUMNS)
    # run --system is its alias: the same bytes, and no scenario flag
    alias = tmp_path / "alias.csv"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim",
            "run",
            "--system",
            str(SSP),
            "--coupling",
            "jacobi",
            "--out",
            str(alias),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert alias.read_bytes() == out.read_bytes()
    p = subprocess.run(
        [sys.executable, "-m", "cosim", "run", "--system", str(SSP), "--lambda-u", "2"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert p.returncode == 2 and "--lambda-u does not apply" in p.stderr
    # the subcommand has no scenario flag to refuse: argparse does not know it
    p = subprocess.run(
        [sys.executable, "-m", "cosim", "system", str(SSP), "--lambda-u", "2"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert p.returncode == 2 and "unrecognized arguments: --lambda-u 2" in p.stderr


def _corrupt_copy(tmp_path, old: str, new: str, after: str = "") -> Path:
    """The SSP with the first ``old`` after the first ``after`` replaced by ``new``."""
    out = tmp_path / "corrupt.ssp"
    with zipfile.ZipFile(SSP) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == "SystemStructure.ssd":
                start = data.index(after.encode())
                assert old.encode() in data[start:]
                data = data[:start] + data[start:].replace(old.encode(), new.encode(), 1)
            dst.writestr(info, data)
    return out


@pytest.mark.parametrize(
    "old,new,after,expected",
    [
        ('stopTime="10.0"', 'stopTime="ten"', "", "stopTime"),
        ('<ssv:Real value="0.1" />', '<ssv:Real value="abc" />', "", "not a valid Real"),
        ('endElement="plant"', 'endElement="plantX"', "", "plantX"),
        # The sample period's value, not the plant's omega_c of the same 0.01.
        (
            '<ssv:Real value="0.01" />',
            '<ssv:Real value="0.0" />',
            '<ssv:Parameter name="sample_period">',
            "sample_period > 0",
        ),
    ],
)
def test_corrupt_ssp_is_a_one_line_error(built, tmp_path, old, new, after, expected):
    bad = _corrupt_copy(tmp_path, old, new, after)
    p = subprocess.run(
        [sys.executable, "-m", "cosim", "system", str(bad), "--out", str(tmp_path / "x.csv")],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert p.returncode == 2, p.stderr
    assert expected in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "x.csv").exists()


def test_the_system_files_leave_an_infinite_default_to_the_fmu():
    """tau_max's default inf (no torque limit) is the FMU's start: the description leaves
    it out (libcosim reads no INF in an SSP); a finite limit is written as any value."""
    from cosim.config import make_scenario
    from cosim.system import SystemFileError, closed_loop_system

    default = closed_loop_system(make_scenario("demo", controller="smc-ann"))
    plant = default.components[0].parameters
    assert "tau_max" not in plant and plant["fc1"] == 0.0 and plant["omega_c"] == 0.01
    limited = closed_loop_system(
        make_scenario("demo", controller="smc-ann", plant={"tau_max": 0.3})
    )
    assert limited.components[0].parameters["tau_max"] == 0.3
    from cosim.system.description import _finite_values

    with pytest.raises(SystemFileError, match="cannot set m2 = inf"):
        _finite_values({"m2": math.inf})


# -- the system master on the divergence paths ------------------------------------------

CONTROLLER_COLUMNS = ["tau", "s", "d_hat", "kappa"]


@pytest.fixture(scope="module")
def fmu_dir():
    for name in ("FurutaPendulum.fmu", "SmcAnnController.fmu"):
        if not (BUILD / name).is_file():
            pytest.skip(f"{BUILD / name} not built: run 'make fmu'")
    return BUILD


def quiet(*_):
    pass


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_the_paper_preset_diverges_at_the_python_masters_row(fmu_dir, coupling):
    scenario = make_scenario("paper", controller="smc-sat")
    expected = simulate(scenario, backend="python")
    got = run_system(closed_loop_system(scenario), fmu_dir, coupling, log=quiet)
    if coupling == "gauss-seidel":
        assert got.diverged_at == pytest.approx(expected.diverged_at, abs=1e-12)
    else:  # one step of delay (README): later, still within a fraction of a second
        assert expected.diverged_at < got.diverged_at < 0.2
    assert "> pi/2" in got.reason
    last = got.frame.iloc[-1]
    assert last[CONTROLLER_COLUMNS].isna().all() and abs(last["theta2"]) > math.pi / 2
    assert np.isfinite(got.frame.iloc[:-1].to_numpy()).all()
    if coupling == "gauss-seidel":
        np.testing.assert_allclose(
            got.frame.to_numpy(), expected.frame.to_numpy(), rtol=0, atol=1e-12
        )


def test_a_discarded_plant_step_ends_the_run_at_the_next_point(fmu_dir):
    scenario = make_scenario(
        "demo",
        controller="smc-sgn",
        theta2_0=0.0,
        omega1_0=0.5,
        omega2_0=-0.05,
        zeta=1e300,
        t_end=1.0,
    )
    got = run_system(closed_loop_system(scenario), fmu_dir, log=quiet)
    assert got.diverged_at == pytest.approx(0.02, abs=1e-12)
    assert got.reason == "plant discarded the step from t = 0.01 s"
    assert got.frame["time"].tolist() == pytest.approx([0.0, 0.01, 0.02], abs=1e-12)
    assert got.frame.iloc[-1].drop("time").isna().all()
    assert np.isfinite(got.frame.iloc[:2].to_numpy()).all()


def test_non_finite_controller_outputs_end_the_run(fmu_dir):
    from test_divergence import alpha_u_with_zero_input_gain

    alpha_u = alpha_u_with_zero_input_gain(0.01)
    scenario = make_scenario("demo", theta2_0=0.01, alpha_u=alpha_u, t_end=1.0)
    messages = []
    got = run_system(
        closed_loop_system(scenario),
        fmu_dir,
        log=lambda i, status, c, msg: messages.append((i, status, msg)),
    )
    assert got.diverged_at == 0.0
    assert got.reason == "the controller's outputs are not finite"
    assert len(got.frame) == 1 and got.frame.iloc[0][CONTROLLER_COLUMNS].isna().all()
    assert got.frame.iloc[0]["theta2"] == 0.01
    # RunResult.rows holds floats: the empty controller columns are NaN, as in the loop's
    assert all(isinstance(v, float) for row in got.rows for v in row), got.rows
    assert all(math.isnan(v) for v in got.rows[0][5:])
    assert any(
        i == "controller" and status == "warning" and "M_s" in msg for i, status, msg in messages
    ), messages


def test_a_stop_time_off_the_step_grid_and_an_unknown_coupling_are_refused(fmu_dir):
    desc = closed_loop_system(make_scenario("demo", t_end=1.0))
    with pytest.raises(
        SystemFileError, match="stop time 1.005 s is not a whole number of steps of 0.01 s"
    ):
        run_system(replace(desc, stop_time=1.005), fmu_dir, log=quiet)
    with pytest.raises(SystemFileError, match="unknown coupling 'gs'; known: gauss-seidel, jacobi"):
        run_system(desc, fmu_dir, "gs", log=quiet)
    got = run_system(replace(desc, start_time=0.5, stop_time=1.0), fmu_dir, log=quiet)
    assert got.frame["time"].iloc[0] == 0.5 and len(got.frame) == 51


@pytest.mark.parametrize(
    "steps, off, on_grid",
    [
        (100, 1e-8, True),  # within the tolerance 1e-9 x 100 steps
        (1, 1.5e-9, False),  # beyond 1e-9 x max(1, 1) steps
        (1, 0.5e-9, True),  # within it
    ],
)
def test_the_stop_time_grid_rule_is_the_scenarios(fmu_dir, steps, off, on_grid):
    """A stop time counts as a whole number of steps by the rule of a scenario's t_end
    (cosim.config: within 1e-9 x max(1, steps) steps); such a run has steps + 1 rows."""
    from cosim.config import ScenarioError

    h = 0.01
    stop = h * (steps + off)
    try:
        make_scenario("demo", t_end=stop, step=h)
        scenario_accepts = True
    except ScenarioError:
        scenario_accepts = False
    assert scenario_accepts is on_grid
    desc = replace(closed_loop_system(make_scenario("demo", t_end=1.0)), stop_time=stop)
    if on_grid:
        got = run_system(desc, fmu_dir, log=quiet)
        assert not got.diverged and len(got.rows) == steps + 1
    else:
        with pytest.raises(SystemFileError, match="is not a whole number of steps of 0.01 s"):
            run_system(desc, fmu_dir, log=quiet)


def test_a_system_without_the_controllers_outputs_is_refused(fmu_dir):
    """The master logs the plant's outputs and the controller's tau, s, d_hat, kappa."""
    desc = closed_loop_system(make_scenario("demo", t_end=1.0))
    plant_only = replace(desc, components=(desc.component("plant"),), connections=())
    with pytest.raises(SystemFileError) as info:
        run_system(plant_only, fmu_dir, log=quiet)
    assert str(info.value) == "no component has an output 'tau' to log"


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_inputs_whose_sources_share_no_array_are_copied_to_the_same_run(fmu_dir, coupling):
    """The master feeds an input array that is a slice of its sources' output array
    without a copy; when the connections are listed in another order, the controller's
    four inputs are no consecutive slice and are copied in before each set.  Oracle: the
    same system with its connections in the order of the description, bit for bit."""
    desc = closed_loop_system(make_scenario("demo", t_end=1.0))
    to_controller = [c for c in desc.connections if c.end[0] == "controller"]
    assert len(to_controller) == 4
    others = [c for c in desc.connections if c.end[0] != "controller"]
    permuted = replace(desc, connections=(*others, *to_controller[::-1]))
    shared = run_system(desc, fmu_dir, coupling, log=quiet)
    copied = run_system(permuted, fmu_dir, coupling, log=quiet)
    assert not shared.diverged and len(shared.rows) == 101
    assert copied.names == shared.names
    assert copied.rows == shared.rows


def test_run_ssp_hands_the_fmus_messages_to_the_log_given(built, tmp_path):
    """In this process (the CLI's test runs a subprocess): an SSP with a boundary layer phi
    the controller FMU refuses raises FmuError, and its words reach the caller's log."""
    from cosim.system.simulation import run_ssp

    bad = _corrupt_copy(tmp_path, '<ssv:Real value="0.4" />', '<ssv:Real value="-0.4" />', '"phi">')
    messages = []
    with pytest.raises(FmuError, match="phi"):
        run_ssp(bad, log=lambda *m: messages.append(m))
    assert any(m[0] == "controller" and "phi" in m[3] for m in messages), messages
    # and the committed SSP runs to its stop time, silently
    quiet_run = run_ssp(SSP, log=lambda *m: messages.append(m))
    assert not quiet_run.diverged and len(quiet_run.rows) == 1001


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_a_failing_exchange_call_ends_the_system_run_with_an_error(fmu_dir, coupling, monkeypatch):
    """The FMUs of the project never fail a get or set in a run (the plant's outputs stay
    finite, so the controller's inputs are never refused): a set answering fmi2Error is
    made here, at the third step (Gauss-Seidel sets in the exchange before the row,
    Jacobi after it)."""
    from cosim.fmu import common

    original = common.RealPort.raw_set
    count = [0]

    def failing_raw_set(port):
        call, inst, what = original(port)

        def answer():
            count[0] += 1
            return 3 if count[0] == 5 else call()

        return answer, inst, what

    monkeypatch.setattr(common.RealPort, "raw_set", failing_raw_set)
    desc = closed_loop_system(make_scenario("demo", t_end=1.0))
    with pytest.raises(FmuError, match=r"^(plant|controller): fmi2SetReal returned error"):
        run_system(desc, fmu_dir, coupling, log=quiet)
    assert count[0] == 5


def test_a_step_answered_with_a_warning_is_taken(fmu_dir, monkeypatch):
    """fmi2Warning is no discard: the run goes on, and it is the run without the warning."""
    from cosim.fmu import common

    original = common._Instance.raw_do_step

    def warning_at_one_step(inst, h):
        call, start, same = original(inst, h)

        def answer():
            status = call()
            return 1 if status == 0 and abs(start.value - 0.3) < 1e-9 else status

        return answer, start, same

    desc = closed_loop_system(make_scenario("demo", t_end=1.0))
    plain = run_system(desc, fmu_dir, log=quiet)
    monkeypatch.setattr(common._Instance, "raw_do_step", warning_at_one_step)
    warned = run_system(desc, fmu_dir, log=quiet)
    assert not warned.diverged and warned.rows == plain.rows
