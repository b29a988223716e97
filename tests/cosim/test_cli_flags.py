"""Every scenario flag of ``python -m cosim run`` reaches the run (README, "run flags").

Oracle: the independent golden generator (``tests/golden/generate_golden.py``:
the plant from sympy's Lagrangian, the controller written from the
specification, no import of the project) replays the CSV that ``run`` wrote
with the flag's scenario: the first row is the initial state, each row's
controller columns are the generator's controller at that row's state (its
RBF weights adapted along the same rows), each next state is the
generator's RK4 step of the true plant with the logged torque, at the
logged times k h.  A flag that did not reach the controller, the plant (the
FMU's parameters) or the master's grid leaves a mismatch; each case also
checks that the replay *without* the flag does not match, so the flag
changes what is compared.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from contract import SMC_COLUMNS as COLUMNS

from cosim import cli

STATE = ["theta1", "theta2", "omega1", "omega2"]
CONTROL = ["tau", "s", "d_hat", "kappa"]
# Row by row, the same formulas in another evaluation order (sympy's
# expressions, numpy's solve): rounding ~1e-16 relative per row, no
# accumulation (each row restarts from the logged state).  1e-9 relative
# (and 1e-12 absolute for values near zero) is 10^6 times that, far below
# the effect of any flag below (>= 1e-4 relative somewhere in 50 rows).
RTOL, ATOL = 1e-9, 1e-12
T_END = 0.5

# (flag, value, name in the generator's settings or "plant.NAME")
CASES = [
    ("--controller", "smc-sgn", "controller"),
    ("--controller", "smc-sat", "controller"),
    ("--theta1-0", "0.05", "theta1_0"),
    ("--theta2-0", "0.1", "theta2_0"),
    ("--omega1-0", "0.3", "omega1_0"),
    ("--omega2-0", "-0.2", "omega2_0"),
    ("--theta1-ref", "0.1", "theta1_ref"),
    ("--param-error", "0.05", "param_error"),
    ("--alpha-a", "0.2", "alpha_a"),
    ("--alpha-u", "0.8", "alpha_u"),
    ("--lambda-a", "0.2", "lambda_a"),
    ("--lambda-u", "2.5", "lambda_u"),
    ("--phi", "0.3", "phi"),
    ("--psi", "0.5", "psi"),
    ("--zeta", "0.2", "zeta"),
    ("--delta", "0.3", "delta"),
    ("--eta", "100", "eta"),
    ("--step", "0.02", "step"),
    ("--t-end", "0.3", "t_end"),
    *[
        ("--plant", f"{n}={v}", f"plant.{n}")
        for n, v in (
            ("m2", 0.45),
            ("l1", 0.06),
            ("l2", 0.18),
            ("I1", 0.003),
            ("I2", 0.0018),
            ("c1", 0.006),
            ("c2", 0.002),
            ("g", 9.7),
        )
    ],
]


def _settings(gen, overrides: dict) -> dict:
    v = gen.resolve({"preset": "demo", "overrides": {}})
    v.update({"controller": "smc-ann", "t_end": T_END})
    v.update(overrides)
    return v


def replay_mismatch(gen, equations, v: dict, plant: dict, frame: pd.DataFrame) -> float:
    """Largest deviation of ``frame`` from the generator's replay, in units of the tolerance."""
    accel, mass, force = equations
    saved = dict(gen.PLANT)
    gen.PLANT.update(plant)  # the generator reads its true plant from PLANT
    try:
        ctrl = gen.Controller(v, mass, force)
        rk4 = gen.make_rk4_step(gen.plant_rhs(accel), v["step"])
        n = round(v["t_end"] / v["step"])
        expected_rows = [(k * v["step"],) for k in range(n + 1)]
        worst = 0.0

        def check(got, want):
            got, want = np.asarray(got, float), np.asarray(want, float)
            err = np.abs(got - want) / (ATOL + RTOL * np.abs(want))
            return float(np.max(err)) if len(got) else 0.0

        if len(frame) != len(expected_rows):
            return np.inf
        worst = max(worst, check(frame["time"], [r[0] for r in expected_rows]))
        x0 = [v[k] for k in ("theta1_0", "theta2_0", "omega1_0", "omega2_0")]
        worst = max(worst, check(frame.iloc[0][STATE], x0))
        states = frame[STATE].to_numpy()
        taus = frame["tau"].to_numpy()
        for k in range(len(frame)):
            worst = max(worst, check(frame.iloc[k][CONTROL], ctrl(list(states[k]))))
            if k + 1 < len(frame):
                worst = max(worst, check(states[k + 1], rk4(list(states[k]), taus[k])))
        return worst
    finally:
        gen.PLANT.clear()
        gen.PLANT.update(saved)


def _value(name: str, text: str):
    if name == "controller":
        return text
    return float(text.split("=")[1]) if name.startswith("plant.") else float(text)


# Every flag with the in-process slave; the plant's parameters also through
# the FMU, whose parameters they must set.
PARAMS = [pytest.param(*c, "python", id=f"{c[0]}={c[1]}-python") for c in CASES] + [
    pytest.param(*c, "fmu", id=f"{c[0]}={c[1]}-fmu") for c in CASES if c[2].startswith("plant.")
]


@pytest.mark.parametrize("flag,text,name,backend", PARAMS)
def test_flag_reaches_the_run(
    flag,
    text,
    name,
    backend,
    golden_generator,
    golden_equations,
    plant_fmu,
    tmp_path,
    monkeypatch,
    capsys,
):
    out = tmp_path / "run.csv"
    monkeypatch.chdir(tmp_path)
    args = ["run", "--backend", backend, "--fmu", str(plant_fmu), "--out", str(out)]
    if name != "t_end":
        args += ["--t-end", str(T_END)]
    status = cli.main([*args, flag, text])
    assert status == 0, capsys.readouterr().err
    frame = pd.read_csv(out)
    assert list(frame.columns) == list(COLUMNS)
    value = _value(name, text)
    plant = {name.split(".")[1]: value} if name.startswith("plant.") else {}
    with_flag = _settings(golden_generator, {} if plant else {name: value})
    assert replay_mismatch(golden_generator, golden_equations, with_flag, plant, frame) <= 1.0
    without = _settings(golden_generator, {})
    assert replay_mismatch(golden_generator, golden_equations, without, {}, frame) > 1.0, (
        f"{flag} {text} does not change the run: the check cannot see it"
    )
