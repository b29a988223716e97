"""The recording's experiment run through the plant FMU: the angles it predicts at the samples.

The plant is a :class:`cosim.plant.FmuPlant` (any plant FMU the master runs; the
native edition by default).  From the first sample to the last it steps from
one sample time to the next, with the recording's torque of the earlier
sample held over the step, as the master holds the controller's torque over a
communication step; inside a step the FMU takes its own RK4 substeps of at
most 5 ms.  One instance serves every simulation of a fit (``fmi2Reset``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from furuta_model import PendulumParameters, PendulumState

from cosim.plant import FmuPlant


class Simulator:
    """Angles of the plant FMU at the sample times of a recording.

    Parameters
    ----------
    fmu : path
        A plant FMU (FMI 2.0 or 3.0, Co-Simulation).

    The instance is released by :meth:`close` (a context manager).
    """

    def __init__(self, fmu: str | Path):
        self.fmu = Path(fmu)
        self._plant = FmuPlant(self.fmu, instance_name="identify", log=_quiet)
        self._fresh = True
        self.runs = 0

    def angles(
        self, params: PendulumParameters, x0: PendulumState, time: np.ndarray, tau: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """Simulated (theta1, theta2) [rad] at ``time`` [s] from ``x0`` at ``time[0]``.

        ``tau[k]`` [N.m] acts from ``time[k]`` to ``time[k + 1]``.

        Returns
        -------
        theta1, theta2 : ndarray
            The angles at every sample time; NaN from where the plant
            discarded a step (its state would have become non-finite).
        n : int
            The number of samples simulated (``len(time)`` unless discarded).
        """
        plant = self._plant
        if not self._fresh:
            plant.reset()
        self._fresh = False
        self.runs += 1
        plant.initialize(params, x0, float(time[0]))
        out = np.full((len(time), 2), np.nan)
        y = plant.outputs()
        out[0] = y[0], y[1]
        step = plant.do_step
        outputs = plant.outputs
        t = time.tolist()
        u = tau.tolist()
        for k in range(len(t) - 1):
            if not step(t[k], t[k + 1] - t[k], u[k]):
                return out[:, 0], out[:, 1], k + 1
            y = outputs()
            out[k + 1] = y[0], y[1]
        return out[:, 0], out[:, 1], len(t)

    def close(self) -> None:
        self._plant.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _quiet(instance, status, category, message):
    """The FMU's messages during a fit: its refusals are raised (cosim.fmu), the rest dropped."""


__all__ = ["Simulator"]
