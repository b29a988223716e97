"""Every FMU runs the code packaged into it (build step fmu_src.packaging.isolate).

pythonfmu runs a slave in its host's ``sys.modules``.  Before the build renamed
the embedded modules, two FMUs embedding ``furuta_model`` ran whichever copy was
imported first, and an in-process test of the FMU ran the working tree's copy
once a test had imported it.  Here:

* a second plant FMU is built from modified sources (internal step 10 ms
  instead of 5 ms); both run in one process, in both orders and interleaved,
  each in a fresh interpreter, and each gives its own results;
* a host that imported the working tree's modules and then broke them (and
  put impostors under the other embedded names) runs the FMU unaffected;
* the modules that ran are the files extracted from the FMU.

Oracle: ``furuta_model.advance`` of the working tree with the internal step
of each build; the FMU with the default step runs the same code, bit for bit.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from furuta_model import PendulumParameters, PendulumState, advance
from numpy.testing import assert_array_equal

ROOT = Path(__file__).resolve().parents[2]
SEED = 20261215
STEP = 0.01
N_STEPS = 60
X0 = PendulumState(0.05, 0.25, -0.2, 0.4)
MODIFIED_SUBSTEP = 0.01  # the modified build's internal step [s] (the project's: 0.005)
TIMEOUT = 300

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def modified_fmu(tmp_path_factory) -> Path:
    """A plant FMU built from a copy of the sources whose internal step is 10 ms."""
    tree = tmp_path_factory.mktemp("modified")
    for folder in ("fmu_src", "controllers"):
        shutil.copytree(ROOT / folder, tree / folder, ignore=shutil.ignore_patterns("__pycache__"))
    paper = tree / "fmu_src" / "embedded" / "furuta_model" / "paper.py"
    text = paper.read_text()
    assert "PLANT_STEP = 0.005\n" in text
    paper.write_text(text.replace("PLANT_STEP = 0.005\n", f"PLANT_STEP = {MODIFIED_SUBSTEP}\n"))
    # The build reads its own tree (fmu_src.packaging.build stages it): only the
    # package fmu_src itself must come from the copy.
    env = {**os.environ, "PYTHONPATH": str(tree)}
    dest = tree / "build"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "fmu_src.packaging.build",
            "--dest",
            str(dest),
            "--only",
            "FurutaPendulum.fmu",
        ],
        cwd=tree,
        env=env,
        check=True,
        capture_output=True,
        timeout=TIMEOUT,
    )
    return dest / "FurutaPendulum.fmu"


def _torques() -> list[float]:
    return [float(t) for t in np.random.default_rng(SEED).uniform(-0.2, 0.2, N_STEPS)]


def _expected(max_substep: float) -> np.ndarray:
    params = PendulumParameters()
    x, rows = tuple(X0), [tuple(X0)]
    for tau in _torques():
        x = advance(x, tau, params, STEP, max_substep=max_substep)
        rows.append(x)
    return np.array(rows)


# Runs FMUs in one fresh interpreter: argv = order ("sequential" or "interleaved"),
# then FMU paths; prints the output rows of each FMU as JSON.
_RUNNER = r"""
import json, sys
from cosim.plant import FmuPlant
from furuta_model import PendulumParameters, PendulumState
mode, paths, taus, x0, step = sys.argv[1], sys.argv[2:], json.loads(sys.stdin.readline()), \
    PendulumState(*json.loads(sys.stdin.readline())), float(sys.stdin.readline())
{prelude}
plants = [FmuPlant(p, instance_name=f"p{{i}}") for i, p in enumerate(paths)]
rows = [[] for _ in plants]
for i, plant in enumerate(plants):
    plant.initialize(PendulumParameters(), x0)
    rows[i].append(plant.outputs())
order = [[i] for i in range(len(plants))] if mode == "sequential" else [list(range(len(plants)))]
for group in order:
    for k, tau in enumerate(taus):
        for i in group:
            assert plants[i].do_step(k * step, step, tau)
            rows[i].append(plants[i].outputs())
for plant in plants:
    plant.close()
print(json.dumps({{"rows": rows, "modules": {{n: getattr(m, "__file__", None)
                  for n, m in sys.modules.items() if n.startswith(("furuta_", "pythonfmu"))}}}}))
"""


def _run(mode: str, fmus: list[Path], prelude: str = "") -> dict:
    stdin = "\n".join([json.dumps(_torques()), json.dumps(list(X0)), repr(STEP)]) + "\n"
    result = subprocess.run(
        [sys.executable, "-c", _RUNNER.format(prelude=prelude), mode, *map(str, fmus)],
        input=stdin,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.splitlines()[-1])


@pytest.mark.parametrize(
    "mode, first_modified",
    [("sequential", False), ("sequential", True), ("interleaved", False), ("interleaved", True)],
)
def test_two_builds_in_one_process_each_run_their_own_code(
    plant_fmu, modified_fmu, mode, first_modified
):
    fmus = [modified_fmu, plant_fmu] if first_modified else [plant_fmu, modified_fmu]
    out = _run(mode, fmus)
    by_fmu = dict(zip(map(str, fmus), out["rows"]))
    assert_array_equal(np.array(by_fmu[str(plant_fmu)]), _expected(0.005))
    assert_array_equal(np.array(by_fmu[str(modified_fmu)]), _expected(MODIFIED_SUBSTEP))
    # The two builds differ by the RK4 truncation error: a test that mixed them up
    # could not pass by the two being equal.
    assert np.abs(_expected(0.005) - _expected(MODIFIED_SUBSTEP)).max() > 1e-9


# Imports the working tree's modules, breaks them, and puts impostors under the
# other plain names the FMU used to embed (an impostor slave that ignores tau).
_SABOTAGE = r"""
import types, furuta_model, furuta_model.integrator
def _broken(*args, **kwargs):
    raise RuntimeError("the working tree's furuta_model ran")
furuta_model.advance = furuta_model.integrator.advance = _broken
furuta_model.dynamics = furuta_model.rk4_step = _broken
for _name in ("furuta_fmi", "furuta_fmi.fmi2", "furuta_fmus", "furuta_pendulum_slave", "pythonfmu",
              "pythonfmu.enums"):
    sys.modules[_name] = types.ModuleType(_name)
"""


def test_a_host_that_imported_and_broke_the_working_tree_runs_the_fmu_unaffected(plant_fmu):
    out = _run("sequential", [plant_fmu], prelude=_SABOTAGE)
    assert_array_equal(np.array(out["rows"][0]), _expected(0.005))


def test_the_modules_that_ran_are_the_files_inside_the_fmu(plant_fmu):
    with zipfile.ZipFile(plant_fmu) as z:
        slave = z.read("resources/slavemodule.txt").decode().strip()
    digest = slave.rsplit("_", 1)[1]
    assert slave == f"furuta_pendulum_slave_{digest}"
    modules = _run("sequential", [plant_fmu])["modules"]
    for name in ("furuta_pendulum_slave", "furuta_model", "furuta_fmi", "furuta_fmus", "pythonfmu"):
        path = modules[f"{name}_{digest}"]
        assert path is not None and f"/resources/{name}_{digest}" in path, (name, path)
        assert not Path(path).is_relative_to(ROOT)  # extracted by fmpy, not the working tree


def test_the_controller_fmu_runs_its_embedded_controllers(tmp_path):
    """The closed loop of FMUs: the controller's code comes from its FMU."""
    script = (
        "import sys, json\nfrom cosim.system import run_ssp\n"
        "run_ssp(sys.argv[1])\n"
        "print(json.dumps({n: getattr(m, '__file__', None) for n, m in sys.modules.items()"
        " if n.startswith(('controllers', 'furuta_model'))}))"
    )
    ssp = ROOT / "build" / "FurutaClosedLoop.ssp"
    if not ssp.is_file():
        pytest.skip(f"{ssp} not built: run 'make fmu'")
    result = subprocess.run(
        [sys.executable, "-c", script, str(ssp)], capture_output=True, text=True, timeout=TIMEOUT
    )
    assert result.returncode == 0, result.stderr
    modules = json.loads(result.stdout.splitlines()[-1])
    embedded = {n: p for n, p in modules.items() if n.startswith("controllers_")}
    assert embedded and all("/resources/controllers_" in p for p in embedded.values())
    # The master imports the working tree's controllers too; the FMU did not use it.
    assert "controllers" in modules and Path(modules["controllers"]).is_relative_to(ROOT)
