"""A model is a folder: a second model, built by the same pipeline, validated and run.

``tests/models/DampedOscillator/`` (m x'' + c x' + k x = F: its variable table, its
model, its physics, its readme and icon) is copied into a staged copy of the tree's
models package; nothing else is edited.  ``python -m fmu_src.packaging.build`` on the
staged tree finds it and builds its four editions (pythonfmu FMI 2.0 and 3.0, native FMI
2.0 and 3.0, as its ``BUILD`` declares); each passes fmpy's validation and runs through
cosim's FMU driver (:func:`cosim.fmu.open_instance`, what the masters use).

Oracle: the closed form of the underdamped oscillator under a constant force,
x(t) = F/k + e^(-sigma t) (A cos(wd t) + B sin(wd t)), independent of the code under
test; and the native edition against the pythonfmu one (the C is a transcription of
the Python keeping its order of operations: equal bit for bit on x86-64 Linux).
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

ROOT = Path(__file__).resolve().parents[2]
FOLDER = Path(__file__).resolve().parent / "DampedOscillator"
NAMES = (
    "DampedOscillator.fmu",
    "fmi3/DampedOscillator.fmu",
    "native/DampedOscillator.fmu",
    "native/fmi3/DampedOscillator.fmu",
)
#: The run: parameters, initial state, constant force, communication step, steps.
PARAMS = {"m": 2.0, "c": 0.8, "k": 8.0}  # zeta = c / (2 sqrt(m k)) = 0.1, w0 = 2 rad/s
X0, V0, FORCE = 1.0, -0.5, 0.6
STEP, STEPS = 0.01, 1000  # 10 s, 3 periods
#: RK4's global error is about T w0 (w0 h)^4 / 120 ~ 3e-12 m for T = 10 s, w0 = 2 rad/s and
#: substeps h = 1 ms, plus rounding over 10^4 substeps (~1e-13; measured: 9.2e-13 in v):
#: 1e-9 has margin for both, and a damping 0.1 % off is 7e-4 away, so a wrong term fails.
CLOSED_FORM_ATOL = 1e-9


def closed_form(t, m, c, k, x0, v0, force):
    """Position and velocity of the underdamped oscillator with a constant force."""
    w0 = math.sqrt(k / m)
    sigma = c / (2.0 * m)
    wd = math.sqrt(w0 * w0 - sigma * sigma)
    a = x0 - force / k
    b = (v0 + sigma * a) / wd
    decay, cos, sin = np.exp(-sigma * t), np.cos(wd * t), np.sin(wd * t)
    x = force / k + decay * (a * cos + b * sin)
    v = decay * ((wd * b - sigma * a) * cos - (sigma * b + wd * a) * sin)
    return np.column_stack([x, v])


def stage(tmp: Path) -> Path:
    """A copy of what the build reads from the tree, the test model added to its models."""
    root = tmp / "tree"
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
    shutil.copytree(ROOT / "fmu_src" / "embedded", root / "fmu_src" / "embedded", ignore=ignore)
    shutil.copytree(ROOT / "controllers", root / "controllers", ignore=ignore)
    shutil.copytree(
        FOLDER, root / "fmu_src" / "embedded" / "furuta_fmus" / FOLDER.name, ignore=ignore
    )
    return root


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("model-folder")
    root = stage(tmp)
    dest = tmp / "build"
    only = [arg for name in NAMES for arg in ("--only", name)]
    env = {**os.environ, "SOURCE_DATE_EPOCH": "1700000000"}
    # a process of its own: the build imports the staged tree's packages, not this one's
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "fmu_src.packaging.build",
            "--root",
            str(root),
            "--dest",
            str(dest),
            *only,
        ],
        cwd=tmp,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert run.returncode == 0, run.stderr
    return {name: dest / name for name in NAMES}


def test_the_staged_folder_is_found_with_nothing_else_edited(tmp_path):
    from fmu_src.packaging.build import EDITIONS, editions

    root = stage(tmp_path)
    found = {e.name for e in editions(root)}
    assert set(NAMES) <= found
    assert found - set(NAMES) == {e.name for e in EDITIONS}
    # it does not ship: the checkout's editions do not have it
    assert not any(e.model == "DampedOscillator" for e in EDITIONS)


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_each_edition_passes_fmpy_validation(built, name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(built[name])) == []


def _run(path: Path) -> np.ndarray:
    from cosim.fmu import open_instance

    with open_instance(path, "oscillator") as fmu:
        fmu.initialize({**PARAMS, "x_0": X0, "v_0": V0, "F": FORCE})
        state = fmu.port(["x", "v"])
        rows = [state.get()]
        for k in range(STEPS):
            assert fmu.do_step(k * STEP, STEP)
            rows.append(state.get())
    return np.array(rows)


@pytest.fixture(scope="module")
def runs(built):
    return {name: _run(path) for name, path in built.items()}


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_each_edition_follows_the_closed_form(runs, name):
    t = STEP * np.arange(STEPS + 1)
    expected = closed_form(t, **PARAMS, x0=X0, v0=V0, force=FORCE)
    assert_allclose(runs[name], expected, rtol=0, atol=CLOSED_FORM_ATOL)
    # the oracle tells a wrong damping apart at this tolerance
    wrong = closed_form(t, PARAMS["m"], PARAMS["c"] * 1.001, PARAMS["k"], X0, V0, FORCE)
    assert np.max(np.abs(wrong - expected)) > 100 * CLOSED_FORM_ATOL


@pytest.mark.slow
@pytest.mark.skipif(
    sys.platform != "linux" or os.uname().machine != "x86_64",
    reason="bit-identity of the transcription is measured on x86-64 Linux",
)
def test_the_native_editions_compute_what_the_python_computes(runs):
    assert_array_equal(runs["native/DampedOscillator.fmu"], runs["DampedOscillator.fmu"])
    assert_array_equal(runs["native/fmi3/DampedOscillator.fmu"], runs["fmi3/DampedOscillator.fmu"])


def test_a_model_that_lacks_a_hook_fails_the_build_naming_it(tmp_path):
    root = stage(tmp_path)
    model = root / "fmu_src" / "embedded" / "furuta_fmus" / FOLDER.name / "model.py"
    text = model.read_text(encoding="utf-8")
    assert "    def advance_model(" in text
    model.write_text(
        text.replace("    def advance_model(", "    def advance_model_renamed("), encoding="utf-8"
    )
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "fmu_src.packaging.build",
            "--root",
            str(root),
            "--dest",
            str(tmp_path / "build"),
            "--only",
            "DampedOscillator.fmu",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 1, run.stderr
    assert run.stderr.splitlines() == [
        "build.py: error: DampedOscillator.fmu: DampedOscillator: the model lacks the hook "
        "advance_model (furuta_fmi.slave.CoSimulationHooks)"
    ], run.stderr
    assert not (tmp_path / "build" / "DampedOscillator.fmu").exists()


#: fmpy's CVode at rtol 1e-10 follows the closed form to ~2e-8 here (measured: 2.1e-8 in v
#: over 10 s); 1e-6 has margin for that, and a damping 0.1 % off is 7e-4 away.
MODEL_EXCHANGE_ATOL = 1e-6


@pytest.mark.slow
@pytest.mark.parametrize(
    "name",
    [
        "fmi3/DampedOscillator.fmu",
        "native/DampedOscillator.fmu",
        "native/fmi3/DampedOscillator.fmu",
    ],
)
def test_the_model_exchange_editions_give_the_closed_forms_derivatives(built, name):
    from fmpy import simulate_fmu

    result = simulate_fmu(
        str(built[name]),
        fmi_type="ModelExchange",
        stop_time=STEPS * STEP,
        output_interval=STEP,
        relative_tolerance=1e-10,
        output=["x", "v"],
        start_values={**PARAMS, "x_0": X0, "v_0": V0, "F": FORCE},
    )
    expected = closed_form(result["time"], **PARAMS, x0=X0, v0=V0, force=FORCE)
    assert len(result) == STEPS + 1
    assert_allclose(
        np.column_stack([result["x"], result["v"]]), expected, rtol=0, atol=MODEL_EXCHANGE_ATOL
    )
