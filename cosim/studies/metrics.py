"""Performance metrics of a closed-loop run, computed from its logged rows.

=================  =========  =====================================================
metric             unit       definition
=================  =========  =====================================================
settling_time      s          first logged t after which |theta2| < 1 deg for good
                              (None if never, or if the run diverged)
iae_theta1         rad.s      integral of |theta1 - theta1_ref| dt (trapezoidal)
iae_theta2         rad.s      integral of |theta2| dt (trapezoidal)
int_tau2           N2.m2.s    integral of tau^2 dt; exact for the zero-order hold:
                              h * sum of tau_k^2 over the applied torques k < N
tv_tau             N.m        total variation sum |tau_{k+1} - tau_k|
final_theta1       rad        theta1 at the last logged point with a finite theta1
=================  =========  =====================================================
"""

from __future__ import annotations

import math

import numpy as np

#: Settling band of the pendulum angle [rad]: 1 degree.
SETTLING_BAND = math.radians(1.0)


def _column(table, name: str) -> np.ndarray:
    """Column ``name`` of a DataFrame or of a ``{name: array}`` mapping, as float64."""
    return np.asarray(table[name], dtype=float)


def settling_time(frame, band: float = SETTLING_BAND) -> float | None:
    """First time after which |theta2| stays below ``band`` [rad] to the end of the run.

    ``frame``: the run's DataFrame, or its columns (``RunResult.columns()``).
    """
    outside = np.flatnonzero(~(np.abs(_column(frame, "theta2")) < band))
    t = _column(frame, "time")
    if len(outside) == 0:
        return float(t[0])
    last = outside[-1]
    return None if last == len(t) - 1 else float(t[last + 1])


def compute_metrics(frame, theta1_ref: float = 0.0, diverged: bool = False) -> dict:
    """The metrics of the module table for one run's rows.

    ``frame``: the run's DataFrame, or its columns (``RunResult.columns()``;
    the same values, so the same metrics bit for bit: every sum is over new
    contiguous arrays of the same values).  For a diverged run the integrals
    cover the logged rows with a torque and ``settling_time`` is None.
    """
    tau_all = _column(frame, "tau")
    theta1 = _column(frame, "theta1")
    ok = ~np.isnan(tau_all)  # the rows with a torque (what dropna(subset=["tau"]) keeps)
    t = _column(frame, "time")[ok]
    tau = tau_all[ok]
    e1 = np.abs(theta1[ok] - theta1_ref)
    e2 = np.abs(_column(frame, "theta2")[ok])
    dt = np.diff(t)
    return {
        "settling_time": None if diverged else settling_time(frame),
        "iae_theta1": float(np.sum(0.5 * (e1[1:] + e1[:-1]) * dt)),
        "iae_theta2": float(np.sum(0.5 * (e2[1:] + e2[:-1]) * dt)),
        "int_tau2": float(np.sum(tau[:-1] ** 2 * dt)),
        "tv_tau": float(np.sum(np.abs(np.diff(tau)))),
        "final_theta1": float(theta1[~np.isnan(theta1)][-1]),
    }
