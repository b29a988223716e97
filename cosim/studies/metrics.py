"""Performance metrics of a closed-loop run, computed from its logged rows.

==================  =========  ===================================================
metric              unit       definition
==================  =========  ===================================================
settling_theta1     s          first logged t after which |theta1 - theta1_ref|
                               < :data:`THETA1_BAND` (1 deg) for good (None if
                               never, or if the run diverged): the base arm
settling_theta2     s          first logged t after which |theta2| <
                               :data:`THETA2_BAND` (1 deg) for good (None if
                               never, or if the run diverged): the pendulum;
                               theta2 wrapped to [-pi, pi) with ``wrap``
iae_theta1          rad.s      integral of |theta1 - theta1_ref| dt (trapezoidal)
iae_theta2          rad.s      integral of |theta2| dt (trapezoidal)
int_tau2            N2.m2.s    integral of tau^2 dt; exact for the zero-order hold:
                               h * sum of tau_k^2 over the applied torques k < N
tv_tau              N.m        total variation sum |tau_{k+1} - tau_k|
final_theta1        rad        theta1 at the last logged point with a finite theta1
==================  =========  ===================================================

"For good" means to the end of the run: the last row outside the band is the
one before the settling time.  ``docs/usage/results.md`` explains each metric.
"""

from __future__ import annotations

import math

import numpy as np

#: Settling band of the pendulum angle theta2 around upright [rad]: 1 degree.
THETA2_BAND = math.radians(1.0)
#: Settling band of the base angle theta1 around theta1_ref [rad]: 1 degree,
#: the pendulum's band.  It is 5.7 counts of the rig's 2048-count encoder
#: (0.18 deg a count: a settled base can be seen as such), and it lies well
#: below the steady-state error that the paper's ANN term is there to remove
#: (SMC with sat keeps about 4 deg in the demo scenario): a band as wide as
#: that error would call such a base settled.
THETA1_BAND = math.radians(1.0)


def _column(table, name: str) -> np.ndarray:
    """Column ``name`` of a DataFrame or of a ``{name: array}`` mapping, as float64."""
    return np.asarray(table[name], dtype=float)


def _settling(t: np.ndarray, error: np.ndarray, band: float) -> float | None:
    """First ``t`` after which ``error`` stays inside the open band (-band, band)."""
    outside = np.flatnonzero(~(np.abs(error) < band))
    if len(outside) == 0:
        return float(t[0])
    last = outside[-1]
    return None if last == len(t) - 1 else float(t[last + 1])


def settling_theta2(frame, band: float = THETA2_BAND, wrap: bool = False) -> float | None:
    """First time after which |theta2| stays below ``band`` [rad] to the end of the run.

    ``frame``: the run's DataFrame, or its columns (``RunResult.columns()``).
    ``wrap``: theta2 wrapped to [-pi, pi) first (a full-circle controller, which
    may bring the pendulum upright a turn away from where it started).
    """
    theta2 = _column(frame, "theta2")
    if wrap:
        theta2 = np.mod(theta2 + np.pi, 2.0 * np.pi) - np.pi
    return _settling(_column(frame, "time"), theta2, band)


def settling_theta1(frame, theta1_ref: float = 0.0, band: float = THETA1_BAND) -> float | None:
    """First time after which |theta1 - theta1_ref| stays below ``band`` [rad] to the end.

    ``frame``: the run's DataFrame, or its columns (``RunResult.columns()``).
    """
    return _settling(_column(frame, "time"), _column(frame, "theta1") - theta1_ref, band)


def compute_metrics(
    frame, theta1_ref: float = 0.0, diverged: bool = False, wrap: bool = False
) -> dict:
    """The metrics of the module table for one run's rows.

    ``wrap``: upright is any whole turn of theta2 for ``settling_theta2`` (a
    full-circle controller, :func:`settling_theta2`); the integrals stay on
    theta2 as logged.

    ``frame``: the run's DataFrame, or its columns (``RunResult.columns()``;
    the same values, so the same metrics bit for bit: every sum is over new
    contiguous arrays of the same values).  For a diverged run the integrals
    cover the logged rows with a torque and both settling times are None.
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
        "settling_theta1": None if diverged else settling_theta1(frame, theta1_ref),
        "settling_theta2": None if diverged else settling_theta2(frame, wrap=wrap),
        "iae_theta1": float(np.sum(0.5 * (e1[1:] + e1[:-1]) * dt)),
        "iae_theta2": float(np.sum(0.5 * (e2[1:] + e2[:-1]) * dt)),
        "int_tau2": float(np.sum(tau[:-1] ** 2 * dt)),
        "tv_tau": float(np.sum(np.abs(np.diff(tau)))),
        "final_theta1": float(theta1[~np.isnan(theta1)][-1]),
    }
