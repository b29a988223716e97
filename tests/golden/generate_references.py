"""Generate the reference results of the model folders,
``fmu_src/embedded/furuta_fmus/<Model>/<Model>_ref.csv``.

Run manually from the repository root, then commit the CSV files::

    .venv/bin/python tests/golden/generate_references.py

Like ``generate_golden.py`` (whose sympy derivation and controller this
reuses), it imports none of the project's code: the references are those of
an independent implementation, the way the Modelica Reference-FMUs ship a
``<Model>_ref.csv`` beside each model.

``FurutaPendulum_ref.csv``
    The plant FMU's default experiment with its default start values and
    input: from theta2(0) = 0.4 rad at rest, tau = 0, 0 s to 10 s every
    0.01 s; integrated with ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-11,
    atol 1e-12) on the equations derived from the Lagrangian.  Columns
    ``time theta1 theta2 omega1 omega2``.
``SmcAnnController_ref.csv``
    The controller FMU's outputs (``tau s d_hat kappa``) for the inputs
    ``theta1 ... omega2`` of each row, with its default parameters (SMC+ANN,
    the demo gains, the +15 % model, 100 Hz): the closed loop of the demo
    scenario from theta2(0) = 0.2 rad with the solve_ivp plant, written as the
    controller sees it.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
MODELS = HERE.parents[1] / "fmu_src" / "embedded" / "furuta_fmus"

_spec = importlib.util.spec_from_file_location("generate_golden", HERE / "generate_golden.py")
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)

#: The plant FMU's default experiment and initial state (written out, not imported).
START, STOP, STEP = 0.0, 10.0, 0.01
PLANT_X0 = (0.0, 0.4, 0.0, 0.0)
PLANT_COLUMNS = ("time", "theta1", "theta2", "omega1", "omega2")
#: The controller FMU's defaults are the demo preset's gains with SMC+ANN.
CONTROLLER_SCENARIO = "demo_smc_ann"


def plant_reference(accel) -> list[tuple]:
    rhs = golden.plant_rhs(accel)
    advance = golden.make_ivp_step(rhs, STEP)
    n = round((STOP - START) / STEP)
    x, rows = list(PLANT_X0), []
    for k in range(n + 1):
        t = START + k * STEP
        rows.append((t, *x))
        if k < n:
            x = advance(x, 0.0, t)
    return rows


def write(rows, columns, path: Path) -> None:
    with open(path, "w", newline="") as f:
        f.write(",".join(f'"{c}"' for c in columns) + "\n")
        for r in rows:
            f.write(",".join(repr(float(v)) for v in r) + "\n")
    print(f"{path}: {len(rows)} rows")


def main() -> int:
    accel, mass, force = golden.derive_equations()
    write(
        plant_reference(accel), PLANT_COLUMNS, MODELS / "FurutaPendulum" / "FurutaPendulum_ref.csv"
    )
    rows = golden.run(golden.SCENARIOS[CONTROLLER_SCENARIO], "ivp", accel, mass, force)
    assert all(math.isfinite(v) for r in rows for v in r)
    write(rows, golden.COLUMNS, MODELS / "SmcAnnController" / "SmcAnnController_ref.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
