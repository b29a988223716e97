"""Generate the golden closed-loop results of ``tests/cosim/test_closed_loop_golden.py``.

Run manually from the repository root, then commit the CSV files::

    .venv/bin/python tests/golden/generate_golden.py

This is an *independent* implementation of the closed loop of issue 2: it
imports none of ``furuta_model``, ``controllers`` or ``cosim``.

* The plant's equations are derived here with sympy from the Lagrangian::

      T = 1/2 (I1 + m2 l1^2 + m2 l2^2 sin^2 th2) th1'^2 + m2 l1 l2 cos th2 th1' th2'
          + 1/2 (I2 + m2 l2^2) th2'^2
      V = m2 g l2 cos th2

  with the Euler-Lagrange equations d/dt dL/dq' - dL/dq = Q and the
  generalized forces Q = (tau - c1 th1', -c2 th2').
  :func:`derive_friction_equations` derives the plant beyond the paper
  (torque limit, Coulomb friction) for the tests; the CSVs do not use it.
* The controller (SMC and SMC+ANN) is re-implemented from the issue's
  specification (surface, M_s, f_s, RBF compensator, update-then-evaluate).
* Master: at t_k = k h read the state, compute u_k, hold tau = u_k over
  [t_k, t_k + h); one row per k = 0..N.

Two golden sets are written per scenario, each 1001 rows x 9 columns with
full-precision (``repr``) floats and the quoted header of the project's
``cosim/results.py``:

``<name>_rk4.csv``
    The plant integrated with this file's own classic RK4 at 2 substeps of
    5 ms per 10 ms communication step: the project's specified integrator, so
    the project must reproduce it to rounding error.
``<name>_ivp.csv``
    The plant integrated with ``scipy.integrate.solve_ivp`` (DOP853,
    rtol 1e-11, atol 1e-12) over each 10 ms interval with the torque held:
    the "exact" sampled-data closed loop; the project differs from it by the
    RK4 truncation error propagated through the loop.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

#: Output folder of the CSV files: this file's folder.
GOLDEN_DIR = Path(__file__).resolve().parent

#: CSV columns, as in the project's result files.
COLUMNS = ("time", "theta1", "theta2", "omega1", "omega2", "tau", "s", "d_hat", "kappa")

#: True plant, paper Sec. "Applied Example" (SI units).
PLANT = {
    "m2": 0.494,
    "l1": 0.05,
    "l2": 0.2,
    "I1": 0.0027,
    "I2": 0.0016,
    "c1": 0.003,
    "c2": 0.001,
    "g": 9.81,
}

#: Published gains, paper Sec. "Applied Example".
PAPER_GAINS = {
    "alpha_a": 0.1,
    "alpha_u": 1.0,
    "lambda_a": 0.1,
    "lambda_u": 1.0,
    "phi": 0.4,
    "psi": 0.4,
    "zeta": 0.1,
    "delta": 0.5,
    "eta": 200.0,
}

#: Scenario settings of the presets, written out from the issue (not imported).
PRESET_VALUES = {
    "paper": {
        **PAPER_GAINS,
        "theta1_0": 0.0,
        "theta2_0": 0.4,
        "omega1_0": 0.0,
        "omega2_0": 0.0,
        "theta1_ref": 0.0,
        "param_error": 0.15,
        "t_end": 10.0,
        "step": 0.01,
    },
}
PRESET_VALUES["demo"] = {**PRESET_VALUES["paper"], "theta2_0": 0.2, "lambda_u": 3.0}

#: Golden scenarios: a preset plus overrides, with the names of
#: ``cosim.config.make_scenario``.  The test builds its Scenario from the same
#: entries.
SCENARIOS = {
    "demo_smc_ann": {"preset": "demo", "overrides": {"controller": "smc-ann"}},
    "demo_smc_sat": {"preset": "demo", "overrides": {"controller": "smc-sat"}},
    "demo_smc_sgn": {"preset": "demo", "overrides": {"controller": "smc-sgn"}},
    "demo_smc_ann_ref": {
        "preset": "demo",
        "overrides": {
            "controller": "smc-ann",
            "theta2_0": 0.15,
            "omega2_0": 0.3,
            "theta1_ref": 0.1,
        },
    },
    # Published gains (marginally stable sliding dynamics) from 0.2 rad.
    "paper_smc_sat_02": {
        "preset": "paper",
        "overrides": {"controller": "smc-sat", "theta2_0": 0.2},
    },
}

#: Plant substep of the RK4 golden set [s]: 200 Hz, the project's spec.
RK4_SUBSTEP = 0.005
#: Tolerances of the solve_ivp golden set (the issue's independent method).
IVP_RTOL, IVP_ATOL = 1e-11, 1e-12

_PARAM_ORDER = ("m2", "l1", "l2", "I1", "I2", "c1", "c2", "g")


def derive_equations():
    """Plant accelerations and the controller's M, f from the Lagrangian (sympy).

    Returns
    -------
    accel : callable(th2, w1, w2, tau, m2, l1, l2, I1, I2, c1, c2, g) -> [a1, a2]
        Angular accelerations of the damped plant [rad/s2].
    mass : callable(th2, m2, l1, l2, I1, I2) -> 2x2 nested list
        Mass matrix M(q) [kg m2].
    force : callable(th2, w1, w2, m2, l1, l2, g) -> [f1, f2]
        Generalized force without torque and damping (gravity minus
        centrifugal/Coriolis terms) [N m].
    """
    import sympy as sp

    t = sp.symbols("t")
    m2, l1, l2, I1, I2, c1, c2, g, tau = sp.symbols("m2 l1 l2 I1 I2 c1 c2 g tau", real=True)
    th1 = sp.Function("th1")(t)
    th2 = sp.Function("th2")(t)
    q = [th1, th2]
    qd = [sp.diff(v, t) for v in q]
    T = (
        sp.Rational(1, 2) * (I1 + m2 * l1**2 + m2 * l2**2 * sp.sin(th2) ** 2) * qd[0] ** 2
        + m2 * l1 * l2 * sp.cos(th2) * qd[0] * qd[1]
        + sp.Rational(1, 2) * (I2 + m2 * l2**2) * qd[1] ** 2
    )
    V = m2 * g * l2 * sp.cos(th2)
    L = T - V
    Q = [tau - c1 * qd[0], -c2 * qd[1]]
    # Euler-Lagrange residuals: d/dt dL/dq' - dL/dq - Q = 0.
    el = [sp.diff(sp.diff(L, qd[i]), t) - sp.diff(L, q[i]) - Q[i] for i in range(2)]

    x2, w1, w2, a1, a2 = sp.symbols("x2 w1 w2 a1 a2", real=True)
    subs = {sp.diff(th1, t, 2): a1, sp.diff(th2, t, 2): a2}
    el = [e.subs(subs) for e in el]
    subs = {sp.diff(th1, t): w1, sp.diff(th2, t): w2}
    el = [e.subs(subs) for e in el]
    el = [sp.expand(e.subs({th2: x2, th1: sp.Symbol("x1")})) for e in el]

    M = sp.Matrix(2, 2, lambda i, j: sp.diff(el[i], (a1, a2)[j]))
    rest = sp.Matrix([sp.simplify(e - M[i, 0] * a1 - M[i, 1] * a2) for i, e in enumerate(el)])
    assert all(sp.diff(r, v) == 0 for r in rest for v in (a1, a2))
    # M a + rest = 0  ->  a = -M^-1 rest; rest contains -tau and the damping.
    acc = sp.simplify(-M.LUsolve(rest))
    f_model = sp.simplify((-rest).subs({tau: 0, c1: 0, c2: 0}))

    accel = sp.lambdify(
        (x2, w1, w2, tau, m2, l1, l2, I1, I2, c1, c2, g), [acc[0], acc[1]], modules="math"
    )
    mass = sp.lambdify((x2, m2, l1, l2, I1, I2), M.tolist(), modules="math")
    force = sp.lambdify((x2, w1, w2, m2, l1, l2, g), [f_model[0], f_model[1]], modules="math")
    return accel, mass, force


def derive_friction_equations():
    """Plant accelerations with a torque limit and smoothed Coulomb friction (sympy).

    Beyond the paper, and not used for the golden CSVs (which are the paper's
    plant): the tests check the project's dynamics against it with friction
    on.  The Euler-Lagrange equations of the same Lagrangian as
    :func:`derive_equations`, with the generalized forces

        Q = (tau_a - c1 th1' - fc1 tanh(th1'/omega_c), -c2 th2' - fc2 tanh(th2'/omega_c))

    where tau_a is the commanded torque clipped to [-tau_max, tau_max].

    Returns
    -------
    accel : callable(th2, w1, w2, tau, m2, l1, l2, I1, I2, c1, c2, g, fc1, fc2, omega_c,
    tau_max) -> [a1, a2]
        Angular accelerations [rad/s2] for the commanded torque ``tau`` [N m].
    force : callable(th2, w1, w2, m2, l1, l2, c1, c2, g, fc1, fc2, omega_c) -> [f1, f2]
        Generalized force without the torque: gravity minus centrifugal/Coriolis
        terms, minus viscous and Coulomb friction [N m].
    """
    import sympy as sp

    t = sp.symbols("t")
    m2, l1, l2, I1, I2, c1, c2, g, tau_a = sp.symbols("m2 l1 l2 I1 I2 c1 c2 g tau_a", real=True)
    fc1, fc2, omega_c = sp.symbols("fc1 fc2 omega_c", positive=True)
    th1 = sp.Function("th1")(t)
    th2 = sp.Function("th2")(t)
    q = [th1, th2]
    qd = [sp.diff(v, t) for v in q]
    T = (
        sp.Rational(1, 2) * (I1 + m2 * l1**2 + m2 * l2**2 * sp.sin(th2) ** 2) * qd[0] ** 2
        + m2 * l1 * l2 * sp.cos(th2) * qd[0] * qd[1]
        + sp.Rational(1, 2) * (I2 + m2 * l2**2) * qd[1] ** 2
    )
    V = m2 * g * l2 * sp.cos(th2)
    L = T - V
    Q = [
        tau_a - c1 * qd[0] - fc1 * sp.tanh(qd[0] / omega_c),
        -c2 * qd[1] - fc2 * sp.tanh(qd[1] / omega_c),
    ]
    el = [sp.diff(sp.diff(L, qd[i]), t) - sp.diff(L, q[i]) - Q[i] for i in range(2)]

    x2, w1, w2, a1, a2 = sp.symbols("x2 w1 w2 a1 a2", real=True)
    el = [e.subs({sp.diff(th1, t, 2): a1, sp.diff(th2, t, 2): a2}) for e in el]
    el = [e.subs({sp.diff(th1, t): w1, sp.diff(th2, t): w2}) for e in el]
    el = [sp.expand(e.subs({th2: x2, th1: sp.Symbol("x1")})) for e in el]

    M = sp.Matrix(2, 2, lambda i, j: sp.diff(el[i], (a1, a2)[j]))
    rest = sp.Matrix([sp.simplify(e - M[i, 0] * a1 - M[i, 1] * a2) for i, e in enumerate(el)])
    assert all(sp.diff(r, v) == 0 for r in rest for v in (a1, a2))
    acc = -M.LUsolve(rest)
    f_all = (-rest).subs({tau_a: 0})

    accel_a = sp.lambdify(
        (x2, w1, w2, tau_a, m2, l1, l2, I1, I2, c1, c2, g, fc1, fc2, omega_c),
        [acc[0], acc[1]],
        modules="math",
    )
    force = sp.lambdify(
        (x2, w1, w2, m2, l1, l2, c1, c2, g, fc1, fc2, omega_c), [f_all[0], f_all[1]], modules="math"
    )

    def accel(
        x2_, w1_, w2_, tau_, m2_, l1_, l2_, I1_, I2_, c1_, c2_, g_, fc1_, fc2_, omega_c_, tau_max_
    ):
        applied = max(-tau_max_, min(tau_max_, tau_))  # the actuator's limit
        return accel_a(
            x2_, w1_, w2_, applied, m2_, l1_, l2_, I1_, I2_, c1_, c2_, g_, fc1_, fc2_, omega_c_
        )

    return accel, force


def resolve(scenario: dict) -> dict:
    """Flat settings of a scenario: its preset's values with the overrides applied."""
    values = dict(PRESET_VALUES[scenario["preset"]])
    values.update(scenario["overrides"])
    return values


class Controller:
    """Sampled SMC / SMC+ANN of the issue's specification, written from scratch."""

    CENTRES = (-1 / 4, -1 / 20, -1 / 40, 0.0, 1 / 40, 1 / 20, 1 / 4)
    WIDTHS = (1 / 2, 1 / 5, 1 / 5, 1 / 15, 1 / 5, 1 / 5, 1 / 2)

    def __init__(self, v: dict, mass, force):
        import numpy as np

        self.np = np
        self.v = v
        k = 1.0 + v["param_error"]
        # The controller's model: m2 l1 l2 I1 I2 scaled, g exact, no damping.
        self.model = {n: PLANT[n] * k for n in ("m2", "l1", "l2", "I1", "I2")}
        self.mass, self.force = mass, force
        self.c = np.array(self.CENTRES) * v["phi"]
        self.w = np.array(self.WIDTHS) * v["psi"]
        self.W = np.zeros(7)

    def __call__(self, x):
        """(tau, s, d_hat, kappa) at state x; adapts the RBF weights (smc-ann)."""
        np, v, p = self.np, self.v, self.model
        th1, th2, w1, w2 = x
        e1 = th1 - v["theta1_ref"]
        s = v["alpha_a"] * w1 + v["lambda_a"] * e1 + v["alpha_u"] * w2 + v["lambda_u"] * th2
        sdot_r = v["lambda_a"] * w1 + v["lambda_u"] * w2
        M = np.array(self.mass(th2, p["m2"], p["l1"], p["l2"], p["I1"], p["I2"]), dtype=float)
        f = np.array(self.force(th2, w1, w2, p["m2"], p["l1"], p["l2"], PLANT["g"]), dtype=float)
        row = np.array([v["alpha_a"], v["alpha_u"]])
        M_s = row @ np.linalg.solve(M, [1.0, 0.0])
        f_s = row @ np.linalg.solve(M, f)
        controller = v["controller"]
        d_hat = 0.0
        if controller == "smc-sgn":
            sw = float(np.sign(s))
        elif controller in ("smc-sat", "smc-ann"):
            sw = min(1.0, max(-1.0, s / v["phi"]))
            if controller == "smc-ann":
                act = np.exp(-0.5 * ((s - self.c) / self.w) ** 2)
                self.W = self.W + v["step"] * v["eta"] * s * act  # Eq. (10), Euler
                d_hat = float(self.W @ act)  # Eq. (9), after the update
        else:
            raise ValueError(f"unknown controller {controller!r}")
        kappa = v["zeta"] + v["delta"] + abs(d_hat)
        tau = -(f_s + d_hat + sdot_r + kappa * sw) / M_s
        return float(tau), float(s), d_hat, kappa


def plant_rhs(accel):
    """dx/dt(x, tau) of the true (damped) plant."""
    p = [PLANT[n] for n in _PARAM_ORDER]

    def rhs(x, tau):
        a1, a2 = accel(x[1], x[2], x[3], tau, *p)
        return (x[2], x[3], a1, a2)

    return rhs


def make_rk4_step(rhs, h: float):
    """Advance x by h with tau held: n = h / RK4_SUBSTEP classic RK4 substeps."""
    n = round(h / RK4_SUBSTEP)
    assert n >= 1 and abs(n * RK4_SUBSTEP - h) < 1e-12
    dt = h / n

    def step(x, tau):
        x = list(x)
        for _ in range(n):
            k1 = rhs(x, tau)
            k2 = rhs([xi + dt / 2 * ki for xi, ki in zip(x, k1)], tau)
            k3 = rhs([xi + dt / 2 * ki for xi, ki in zip(x, k2)], tau)
            k4 = rhs([xi + dt * ki for xi, ki in zip(x, k3)], tau)
            x = [xi + dt * (a + 2 * b + 2 * c + d) / 6 for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
        return x

    return step


def make_ivp_step(rhs, h: float):
    """Advance x by h with tau held, with solve_ivp DOP853 at tight tolerances."""
    from scipy.integrate import solve_ivp

    def step(x, tau, t0):
        sol = solve_ivp(
            lambda _t, y: rhs(y, tau),
            (t0, t0 + h),
            list(x),
            method="DOP853",
            rtol=IVP_RTOL,
            atol=IVP_ATOL,
        )
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed at t = {t0}: {sol.message}")
        return [float(v) for v in sol.y[:, -1]]

    return step


def run(scenario: dict, method: str, accel, mass, force) -> list[tuple]:
    """Rows (time, state, tau, s, d_hat, kappa) of one closed-loop run."""
    v = resolve(scenario)
    h = v["step"]
    n = round(v["t_end"] / h)
    ctrl = Controller(v, mass, force)
    rhs = plant_rhs(accel)
    if method == "rk4":
        rk4 = make_rk4_step(rhs, h)
        advance = lambda x, tau, t: rk4(x, tau)  # noqa: E731
    elif method == "ivp":
        advance = make_ivp_step(rhs, h)
    else:
        raise ValueError(method)
    x = [float(v[k]) for k in ("theta1_0", "theta2_0", "omega1_0", "omega2_0")]
    rows = []
    for k in range(n + 1):
        t = k * h  # computed, never accumulated
        if not all(math.isfinite(xi) for xi in x) or abs(x[1]) > math.pi / 2:
            raise RuntimeError(f"golden run diverged at t = {t}: pick another scenario")
        tau, s, d_hat, kappa = ctrl(x)
        rows.append((t, *x, tau, s, d_hat, kappa))
        if k < n:
            x = advance(x, tau, t)
    return rows


def write_csv(rows, path: Path) -> None:
    """Quoted header, then one line per row of repr (shortest round-trip) floats."""
    with open(path, "w", newline="") as f:
        f.write(",".join(f'"{c}"' for c in COLUMNS) + "\n")
        for r in rows:
            f.write(",".join(repr(float(v)) for v in r) + "\n")


def main(argv=None) -> int:
    names = list(argv if argv else SCENARIOS)
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown:
        print(f"unknown scenario {unknown[0]!r}; known: {', '.join(SCENARIOS)}", file=sys.stderr)
        return 2
    accel, mass, force = derive_equations()
    for name in names:
        for method in ("rk4", "ivp"):
            rows = run(SCENARIOS[name], method, accel, mass, force)
            path = GOLDEN_DIR / f"{name}_{method}.csv"
            write_csv(rows, path)
            last = rows[-1]
            print(
                f"{path.name}: {len(rows)} rows, final theta1 = {last[1]:.6g} rad, "
                f"theta2 = {last[2]:.3g} rad"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
