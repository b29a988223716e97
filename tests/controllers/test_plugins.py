"""Controllers of one's own: ``--controller PATH.py:Class`` / ``module:Class``, their parameters.

Oracle: a plug-in that computes the LQR law with the LQR's own gain, written
in the test, must give the built-in ``lqr`` run bit for bit through the FMU
(the same floats in the same order); the refusals are the protocol's
(:mod:`controllers.protocol`): one line on stderr, exit status 2, no file.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from controllers.lqr import design_gain
from cosim.config import ScenarioError, make_scenario

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "state_feedback.py"


def cosim(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "cosim", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


PLUGIN = '''
from dataclasses import dataclass, field
from typing import NamedTuple
from controllers import Column, ControlDivergence


@dataclass(frozen=True)
class Gains:
    k1: float = field(default=0.0, metadata={{"unit": "N.m/rad", "description": "base"}})
    k2: float = field(default=0.0, metadata={{"unit": "N.m/rad", "description": "pendulum"}})
    k3: float = 0.0
    k4: float = 0.0
    give_up_at: float = field(default=10.0, metadata={{"unit": "rad"}})
    mode: int = 0


class Mine:
    Parameters = Gains

    def __init__(self, scenario, params):
        self.k = (params.k1, params.k2, params.k3, params.k4)
        self.ref = scenario.theta1_ref
        self.p = params

    def step(self, y):
        if abs(y[1]) > self.p.give_up_at:
            raise ControlDivergence("gave up")
        if self.p.mode == 1:
            raise RuntimeError("broken on purpose")
        if self.p.mode == 2:
            return "not a torque"
        k1, k2, k3, k4 = self.k
        tau = -(k1 * (y[0] - self.ref) + k2 * y[1] + k3 * y[2] + k4 * y[3])
        return tau if self.p.mode == 0 else Logged(tau, s=1.0)


class Logged(NamedTuple):
    tau: float
    s: float


class Logging(Mine):
    """Mine, logging two columns: s (1.0 in mode 3) and d_hat (never given: empty)."""

    columns = (Column("s", "rad", "a logged value"), Column("d_hat", "rad/s", "not given"))


class NoStep:
    pass
'''


@pytest.fixture
def plugin(tmp_path):
    path = tmp_path / "mine.py"
    path.write_text(PLUGIN.format())
    return path


def _k_args():
    k = design_gain(make_scenario("demo").controller_model(), 0.01)
    return [a for i, v in enumerate(k, 1) for a in ("--controller-param", f"k{i}={v!r}")]


def test_plugin_with_the_lqr_gain_equals_lqr_bit_for_bit(plant_fmu, plugin, tmp_path):
    a, b = tmp_path / "lqr.csv", tmp_path / "mine.csv"
    p = cosim(
        "run", "--controller", "lqr", "--t-end", "3", "--fmu", plant_fmu, "--out", a, cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr
    p = cosim(
        "run",
        "--controller",
        f"{plugin}:Mine",
        *_k_args(),
        "--t-end",
        "3",
        "--fmu",
        plant_fmu,
        "--out",
        b,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert a.read_bytes() == b.read_bytes()


def test_relative_path_and_default_output_name(plant_fmu, plugin, tmp_path):
    p = cosim(
        "run",
        "--controller",
        "mine.py:Mine",
        *_k_args(),
        "--t-end",
        "0.5",
        "--fmu",
        plant_fmu,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert len(pd.read_csv(tmp_path / "results" / "Mine.csv")) == 51


def test_module_form_names_the_same_class(plant_fmu, tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    for name, out in (("lqr", a), ("controllers.lqr:LqrController", b)):
        p = cosim(
            "run",
            "--controller",
            name,
            "--t-end",
            "1",
            "--fmu",
            plant_fmu,
            "--out",
            out,
            cwd=tmp_path,
        )
        assert p.returncode == 0, p.stderr
    assert a.read_bytes() == b.read_bytes()


def test_help_lists_names_defaults_and_units(plugin, tmp_path):
    p = cosim("run", "--controller", f"{plugin}:Mine", "--controller-param", "help", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[0].startswith("parameters of controller Mine")
    assert [ln.split()[0] for ln in lines[1:]] == ["k1", "k2", "k3", "k4", "give_up_at", "mode"]
    assert "[N.m/rad]" in lines[1] and "base" in lines[1] and "[rad]" in lines[5]
    assert not (tmp_path / "results").exists()


def test_logged_extras_and_divergence(plant_fmu, plugin, tmp_path):
    out = tmp_path / "d.csv"
    p = cosim(
        "run",
        "--controller",
        f"{plugin}:Logging",
        *_k_args(),
        "--controller-param",
        "give_up_at=0.19",
        "--controller-param",
        "mode=3",
        "--fmu",
        plant_fmu,
        "--out",
        out,
        cwd=tmp_path,
    )
    assert p.returncode == 3, p.stderr
    assert "gave up" in p.stderr
    frame = pd.read_csv(out)
    assert list(frame.columns) == [
        "time",
        "theta1",
        "theta2",
        "omega1",
        "omega2",
        "tau",
        "s",
        "d_hat",
    ]  # the columns Logging declares, in order
    assert (frame["s"].iloc[:-1] == 1.0).all() and frame["d_hat"].isna().all()
    assert frame[["tau", "s"]].iloc[-1].isna().all()  # the divergence row


@pytest.mark.parametrize(
    "controller, params, needle",
    [
        ("{p}:Mine", ["k9=1"], "unknown parameter 'k9'"),
        ("{p}:Mine", ["k1=x"], "k1: 'x' is not a number"),
        ("{p}:Mine", ["mode=1.5"], "mode: '1.5' is not a whole number"),
        ("{p}:Mine", ["k1"], "expected NAME=VALUE"),
        ("{p}:Mine", ["k1=1", "k1=2"], "given twice"),
        ("{p}:Missing", [], "does not define 'Missing'"),
        ("{p}:NoStep", [], "has no step(y) method"),
        ("{d}/absent.py:Mine", [], "controller file not found"),
        ("no_such_module_xyz:Mine", [], "cannot import controller module"),
        ("pid", [], "unknown controller 'pid'"),
        ("smc-ann", ["q_theta2=1"], "controller smc-ann: unknown parameter 'q_theta2'"),
    ],
)
def test_bad_controller_input_is_one_line_exit_2(plugin, tmp_path, controller, params, needle):
    out = tmp_path / "x.csv"
    args = [a for v in params for a in ("--controller-param", v)]
    p = cosim(
        "run",
        "--controller",
        controller.format(p=plugin, d=tmp_path),
        *args,
        "--backend",
        "python",
        "--out",
        out,
        cwd=tmp_path,
    )
    assert p.returncode == 2, (p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], p.stderr
    assert not out.exists()


def test_a_file_that_fails_to_load_is_refused(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import no_such_module_xyz\n")
    p = cosim("run", "--controller", f"{bad}:X", "--backend", "python", cwd=tmp_path)
    assert p.returncode == 2
    assert "cannot load controller file" in p.stderr and "ModuleNotFoundError" in p.stderr


@pytest.mark.parametrize(
    "mode, needle", [("1", "broken on purpose"), ("2", "returned 'not a torque'")]
)
def test_a_failing_plugin_is_exit_1_with_one_line(plugin, tmp_path, mode, needle):
    out = tmp_path / "x.csv"
    p = cosim(
        "run",
        "--controller",
        f"{plugin}:Mine",
        "--controller-param",
        f"mode={mode}",
        "--backend",
        "python",
        "--out",
        out,
        cwd=tmp_path,
    )
    assert p.returncode == 1, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and needle in p.stderr, p.stderr
    assert not out.exists()


def test_smc_controller_params_are_its_gains():
    a = make_scenario("demo", controller="smc-sat", controller_params={"lambda_u": "2.5"})
    assert a.params.lambda_u == 2.5
    with pytest.raises(ScenarioError, match="set twice"):
        make_scenario("demo", lambda_u=2.0, controller_params={"lambda_u": 2.5})


def test_the_example_controller_stabilises_the_demo(plant_fmu, tmp_path):
    from cosim.api import simulate
    from cosim.studies.sweep import stabilized

    scenario = make_scenario("demo", controller=f"{EXAMPLE}:StateFeedback")
    assert stabilized(simulate(scenario, plant_fmu))
    limited = make_scenario(
        "demo", controller=f"{EXAMPLE}:StateFeedback", controller_params={"tau_max": 0.05}
    )
    frame = simulate(limited, plant_fmu).frame
    assert frame["tau"].abs().max() <= 0.05


def test_compare_takes_a_plugin_and_lqr_as_further_curves(plant_fmu, tmp_path):
    p = cosim(
        "compare",
        "--controllers",
        f"smc-ann,lqr,{EXAMPLE}:StateFeedback",
        "--controller-param",
        "q_theta2=20",
        "--controller-param",
        "k_theta2=-17",
        "--t-end",
        "2",
        "--fmu",
        plant_fmu,
        "--out-dir",
        tmp_path,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    for name in ("smc-ann", "lqr", "StateFeedback"):
        assert len(pd.read_csv(tmp_path / f"{name}.csv")) == 201
        assert name in p.stdout
    assert (tmp_path / "compare.png").stat().st_size > 0
    p = cosim(
        "compare",
        "--controllers",
        "smc-ann,lqr",
        "--controller-param",
        "k_theta2=1",
        "--fmu",
        plant_fmu,
        "--out-dir",
        tmp_path / "x",
        cwd=tmp_path,
    )
    assert p.returncode == 2 and "no controller of smc-ann, lqr has it" in p.stderr


# -- sweeps ------------------------------------------------------------------------


def _sweep(tmp_path, *args, out="s.csv"):
    return cosim(
        "sweep", *args, "--t-end", "1", "--no-progress", "--out", tmp_path / out, cwd=tmp_path
    )


def test_sweep_columns_and_axes_of_controller_parameters(plant_fmu, plugin, tmp_path):
    p = _sweep(
        tmp_path,
        "--controllers",
        f"lqr,{plugin}:Mine",
        "--grid",
        "theta2_0=0.1,0.2",
        "--workers",
        "0",
        "--fmu",
        plant_fmu,
    )
    assert p.returncode == 0, p.stderr
    frame = pd.read_csv(tmp_path / "s.csv")
    cols = list(frame.columns)
    # the controllers' parameters after the model errors, the outcome after them
    assert cols[cols.index("model_error.I2") + 1 : cols.index("stabilized")] == [
        "q_theta1",
        "q_theta2",
        "q_omega1",
        "q_omega2",
        "r",
        "k1",
        "k2",
        "k3",
        "k4",
        "give_up_at",
        "mode",
    ]
    lqr = frame[frame["controller"] == "lqr"]
    mine = frame[frame["controller"] == f"{plugin}:Mine"]
    assert (lqr["q_theta2"] == 10.0).all() and lqr["k1"].isna().all()
    assert (mine["k1"] == 0.0).all() and mine["q_theta2"].isna().all()
    assert lqr["diverged_at"].isna().all()
    # the same file resumes (empty cells of the other controller's parameters)
    p = _sweep(
        tmp_path,
        "--controllers",
        f"lqr,{plugin}:Mine",
        "--grid",
        "theta2_0=0.1,0.2",
        "--workers",
        "0",
        "--fmu",
        plant_fmu,
        "--resume",
    )
    assert p.returncode == 0 and "4 kept" in p.stdout, p.stderr


def test_sweep_axis_and_fixed_parameter_reach_the_controller(plant_fmu, tmp_path):
    p = _sweep(
        tmp_path,
        "--controllers",
        "lqr",
        "--grid",
        "q_theta2=1,100",
        "--controller-param",
        "r=0.5",
        "--workers",
        "0",
        "--fmu",
        plant_fmu,
    )
    assert p.returncode == 0, p.stderr
    frame = pd.read_csv(tmp_path / "s.csv")
    assert list(frame["q_theta2"]) == [1.0, 100.0] and (frame["r"] == 0.5).all()
    # each row is the run of its weights: the same metric as a direct run
    from cosim.api import simulate
    from cosim.studies.metrics import compute_metrics

    direct = simulate(
        make_scenario(
            "demo", controller="lqr", t_end=1.0, controller_params={"q_theta2": 100.0, "r": 0.5}
        ),
        plant_fmu,
    )
    assert frame["int_tau2"].iloc[1] == compute_metrics(direct.frame)["int_tau2"]
    assert frame["int_tau2"].iloc[0] != frame["int_tau2"].iloc[1]


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--controllers", "lqr,smc-sat", "--grid", "q_theta2=1,2"], "not a parameter of smc-sat"),
        (["--controllers", "lqr", "--grid", "k9=1,2"], "unknown sweep setting 'k9'"),
        (["--controllers", "lqr", "--grid", "r=0,1"], "r must be > 0"),
        (
            ["--controllers", "lqr", "--grid", "r=1,2", "--controller-param", "r=1"],
            "both --controller-param and a grid axis",
        ),
        (["--controllers", "lqr,nope.py:X"], "controller file not found"),
    ],
)
def test_sweep_refusals(tmp_path, args, needle):
    p = _sweep(tmp_path, *args, "--workers", "0")
    assert p.returncode == 2, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and needle in p.stderr, p.stderr
    assert not (tmp_path / "s.csv").exists()


@pytest.mark.slow
def test_sweep_of_lqr_and_a_plugin_on_dask_equals_inline(plant_fmu, plugin, tmp_path):
    args = [
        "--controllers",
        f"lqr,{plugin}:Mine",
        "--grid",
        "theta2_0=0.1:0.3:5",
        "--fmu",
        plant_fmu,
    ]
    assert _sweep(tmp_path, *args, "--workers", "0", out="a.csv").returncode == 0
    p = _sweep(tmp_path, *args, "--workers", "2", out="b.csv")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    # pythonfmu 0.7's extra DECREF of the slave module's dict (offset by the slaves)
    # corrupted the heap; glibc said so at the workers' shutdown
    assert "corrupted" not in p.stderr and "free()" not in p.stderr, p.stderr
