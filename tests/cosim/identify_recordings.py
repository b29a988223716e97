"""Synthetic recordings of the project's plant with known parameters (for the identify tests).

Written with the embedded model's Python integrator (:func:`furuta_model.integrator.advance`),
not the FMU that the fit runs (the native edition, C): the torque is held over
each sample interval, as the fit assumes; the angles are then given noise and
quantised to an encoder's counts.
"""

from __future__ import annotations

import csv
import math

import numpy as np
from furuta_model import PendulumParameters, PendulumState
from furuta_model.integrator import advance

#: The plant of the recordings: the paper's pendulum with a rig's friction.
TRUE = PendulumParameters(c1=0.003, c2=0.0008, fc1=0.004, fc2=0.0015)
#: Released hanging, 0.6 rad off, at rest (the model's theta2 is from upright).
X0 = PendulumState(theta1=0.1, theta2=math.pi - 0.6, omega1=0.0, omega2=0.0)
#: 50 Hz for 8 s.
RATE, DURATION = 50.0, 8.0
#: Encoder counts per turn and the angles' noise [rad] before quantisation.
COUNTS, NOISE = 2048, 0.002


def excitation(t: np.ndarray) -> np.ndarray:
    """A multi-sine torque [N.m] around the arm's and the pendulum's frequencies."""
    return (
        0.03 * np.sin(2 * np.pi * 0.6 * t)
        + 0.02 * np.sin(2 * np.pi * 1.7 * t + 1.0)
        + 0.015 * np.sin(2 * np.pi * 3.1 * t + 2.0)
    )


def write_recording(
    path,
    params=TRUE,
    x0=X0,
    torque: bool = True,
    seed: int = 1,
    duration: float = DURATION,
    times=None,
) -> dict:
    """Write a recording CSV at ``path``; return the true values.

    ``times``: the sample times [s] (default: RATE for ``duration``).
    """
    if times is None:
        n = int(round(duration * RATE)) + 1
        t = np.arange(n) / RATE  # time as a count of samples (t_k = k h)
    else:
        t = np.asarray(times, dtype=float)
        n = len(t)
    tau = excitation(t) if torque else np.zeros(n)
    x = tuple(x0)
    states = [x]
    for k in range(n - 1):
        x = advance(x, float(tau[k]), params, float(t[k + 1] - t[k]))
        states.append(x)
    states = np.array(states)
    rng = np.random.default_rng(seed)
    q = 2 * np.pi / COUNTS
    angles = states[:, :2] + rng.normal(0.0, NOISE, size=(n, 2))
    angles = np.round(angles / q) * q
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", "theta1", "theta2", *(["tau"] if torque else [])])
        for k in range(n):
            w.writerow(
                [
                    repr(float(t[k])),
                    repr(float(angles[k, 0])),
                    repr(float(angles[k, 1])),
                    *([repr(float(tau[k]))] if torque else []),
                ]
            )
    return {"params": params, "x0": x0, "states": states}
