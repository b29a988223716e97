"""Each model folder's reference result, run through its built FMU; its readme, shipped in it.

Oracle: ``fmu_src/embedded/furuta_fmus/<Model>/<Model>_ref.csv``, written by
``tests/golden/generate_references.py``, an implementation that imports none
of the project (the plant's equations derived with sympy from the Lagrangian,
integrated with solve_ivp; the controller written from the paper).
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_array_less

from cosim.fmu import FmuInstance
from fmu_src.packaging.build import EDITIONS

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "fmu_src" / "embedded" / "furuta_fmus"
STATES = ("theta1", "theta2", "omega1", "omega2")
CONTROLLER_OUTPUTS = ("tau", "s", "d_hat", "kappa")
H = 0.01
# The plant FMU integrates with RK4 at 5 ms, the reference with DOP853 at rtol
# 1e-11: over 10 s of a pendulum swinging through hanging (|omega| up to 19 rad/s)
# the RK4 truncation error grows to 1.3e-4 of theta1's range (measured); 1e-3 of
# each column's range bounds it with room, and a wrong equation is off by far more.
PLANT_RANGE_TOL = 1e-3
# The controller is a function of the inputs and its weights: both implementations
# compute the same formulas in another order (numpy's 2x2 solve against the written-
# out one), a few ulp apart (measured: 4e-16 of tau's range over the 1000 steps).
CONTROLLER_RANGE_TOL = 1e-12


def _reference(model: str) -> pd.DataFrame:
    return pd.read_csv(MODELS / model / f"{model}_ref.csv")


def _within(got: np.ndarray, want: np.ndarray, tol: float) -> None:
    span = want.max(axis=0) - want.min(axis=0)
    assert_array_less(np.abs(got - want).max(axis=0), tol * span)


def test_the_plant_fmu_reproduces_its_reference(plant_fmu):
    ref = _reference("FurutaPendulum")
    assert list(ref.columns) == ["time", *STATES]
    with FmuInstance(plant_fmu, "plant", log=lambda *m: None) as fmu:
        fmu.initialize({})  # the default start values, tau = 0 (its start)
        outputs = fmu.port(STATES)
        rows = [outputs.get()]
        for k in range(len(ref) - 1):
            assert fmu.do_step(k * H, H)
            rows.append(outputs.get())
    _within(np.array(rows), ref[list(STATES)].to_numpy(), PLANT_RANGE_TOL)


def test_the_controller_fmu_reproduces_its_reference():
    fmu_path = ROOT / "build" / "SmcAnnController.fmu"
    if not fmu_path.is_file():
        pytest.skip(f"{fmu_path} not built: run 'make fmu'")
    ref = _reference("SmcAnnController")
    with FmuInstance(fmu_path, "controller", log=lambda *m: None) as fmu:
        fmu.initialize({})  # its defaults
        inputs, outputs = fmu.port(STATES), fmu.port(CONTROLLER_OUTPUTS)
        got = []
        for k, x in enumerate(ref[list(STATES)].itertuples(index=False)):
            inputs.set(tuple(x))
            got.append(outputs.get())
            assert fmu.do_step(k * H, H)
    _within(np.array(got), ref[list(CONTROLLER_OUTPUTS)].to_numpy(), CONTROLLER_RANGE_TOL)


@pytest.mark.parametrize("fmu, model", [(e.name, e.model) for e in EDITIONS])
def test_each_fmu_ships_its_model_readme(fmu, model):
    path = ROOT / "build" / fmu
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu'")
    with zipfile.ZipFile(path) as z:
        shipped = z.read("documentation/readme.md")
    assert shipped == (MODELS / model / "readme.md").read_bytes()
