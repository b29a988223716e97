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
import pandas as pd

#: Settling band of the pendulum angle [rad]: 1 degree.
SETTLING_BAND = math.radians(1.0)


def settling_time(frame: pd.DataFrame, band: float = SETTLING_BAND) -> float | None:
    """First time after which |theta2| stays below ``band`` [rad] to the end of the run."""
    outside = np.flatnonzero(~(np.abs(frame["theta2"].to_numpy()) < band))
    t = frame["time"].to_numpy()
    if len(outside) == 0:
        return float(t[0])
    last = outside[-1]
    return None if last == len(t) - 1 else float(t[last + 1])


def compute_metrics(frame: pd.DataFrame, theta1_ref: float = 0.0,
                    diverged: bool = False) -> dict:
    """The metrics of the module table for one run's rows.

    For a diverged run the integrals cover the logged rows with a torque and
    ``settling_time`` is None.
    """
    ok = frame.dropna(subset=["tau"])
    t = ok["time"].to_numpy()
    tau = ok["tau"].to_numpy()
    e1 = np.abs(ok["theta1"].to_numpy() - theta1_ref)
    e2 = np.abs(ok["theta2"].to_numpy())
    dt = np.diff(t)
    return {
        "settling_time": None if diverged else settling_time(frame),
        "iae_theta1": float(np.sum(0.5 * (e1[1:] + e1[:-1]) * dt)),
        "iae_theta2": float(np.sum(0.5 * (e2[1:] + e2[:-1]) * dt)),
        "int_tau2": float(np.sum(tau[:-1] ** 2 * dt)),
        "tv_tau": float(np.sum(np.abs(np.diff(tau)))),
        "final_theta1": float(frame["theta1"].dropna().iloc[-1]),
    }
