"""The rules of a run: its columns, when it ends, its rows and its :class:`RunResult`.

One row per communication point t_k = t0 + k h (computed, never
accumulated), in the columns of :func:`run_columns`: the time, the plant's
outputs read at t_k, then the controller's torque and the columns it logs
(and, with a sensor model, those the sensor logs: :mod:`cosim.sensor`).

A run *diverges* at the first t_k where

* a plant output is not finite, or |theta2| > pi/2 (the pendulum has fallen
  below the horizontal; :func:`divergence_reason`), unless the controller
  handles the full circle (:func:`controllers.handles_full_circle`: a
  swing-up starts below it); that row keeps the outputs and empty controller
  columns;
* the controller has no torque there (the SMC's input gain M_s vanishes:
  :class:`controllers.ControlDivergence` in Python, non-finite outputs of the
  controller FMU); the same row;
* the plant (in a system: any FMU) discards the step that should reach t_k:
  a row of t_k only.

and the run stops there.  The master's one loop (:func:`cosim.loop.run_steps`)
applies these rules and writes the rows with :class:`RunLog`, for the
single-FMU loop and the system master (:mod:`cosim.system.simulation`) alike,
so that their CSVs agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .variables import PLANT_OUTPUTS, TORQUE

#: The first column of a run: the communication point [s].
TIME = "time"

#: |theta2| beyond which a run counts as diverged [rad]: below the horizontal.
THETA2_LIMIT = math.pi / 2

_NAN = float("nan")


def run_columns(controller_columns=()) -> tuple[str, ...]:
    """The CSV columns of a run whose controller logs ``controller_columns`` besides tau."""
    return (TIME, *PLANT_OUTPUTS, TORQUE, *controller_columns)


def divergence_reason(y) -> str:
    """Why the measured outputs ``y`` = (theta1, theta2, omega1, omega2) end a run ("" if not)."""
    if not all(math.isfinite(v) for v in y):
        return "an output is not finite"
    if abs(y[1]) > THETA2_LIMIT:
        return f"|theta2| = {abs(y[1]):.4g} rad > pi/2"
    return ""


def discard_reason(component: str, t: float) -> str:
    """Why a run ends when ``component`` discards the step from ``t`` [s]."""
    return f"{component} discarded the step from t = {t:.10g} s"


@dataclass
class RunResult:
    """Outcome of one closed-loop run.

    Attributes
    ----------
    rows : list of tuple
        One tuple of floats per logged communication point, in the order of
        ``columns``.
    diverged_at : float or None
        Time of the divergence row [s], None if the run reached t_end.
    reason : str
        Why it diverged ("" if it did not).
    names : tuple of str
        The columns (:func:`run_columns`; default: those of a controller that logs
        nothing besides the torque).
    """

    rows: list
    diverged_at: float | None = None
    reason: str = ""
    names: tuple = field(default_factory=run_columns)
    _frame: object = field(default=None, init=False, repr=False, compare=False)
    _columns: object = field(default=None, init=False, repr=False, compare=False)

    @property
    def diverged(self) -> bool:
        return self.diverged_at is not None

    @property
    def frame(self):
        """The rows as a pandas DataFrame, columns :attr:`names` (built on first use).

        Built on demand: pandas costs a third of a second to import, more
        than a ten-second run, and writing the CSV does not need it
        (:func:`cosim.results.write_rows`).
        """
        if self._frame is None:
            import pandas as pd

            self._frame = pd.DataFrame(self.rows, columns=list(self.names))
        return self._frame

    def columns(self) -> dict:
        """The rows as ``{column: numpy float64 array}``, the values of :attr:`frame`
        (built on first use; read-only by convention).

        For the many runs of a sweep: a fraction of the cost of the DataFrame.
        """
        if self._columns is None:
            import numpy as np

            table = np.array(self.rows, dtype=float).reshape(-1, len(self.names))
            self._columns = {c: np.ascontiguousarray(table[:, i]) for i, c in enumerate(self.names)}
        return self._columns


class RunLog:
    """The rows of one run as the rules of the module docstring make them.

    Parameters
    ----------
    names : tuple of str
        The columns (:func:`run_columns`).
    """

    def __init__(self, names: tuple):
        self.names = tuple(names)
        self.rows: list = []
        #: Append one regular row ``(t, *outputs, tau, *logged)`` (the hot path).
        self.append = self.rows.append
        self._no_control = (_NAN,) * (len(self.names) - 1 - len(PLANT_OUTPUTS))
        self._nothing = (_NAN,) * (len(self.names) - 1)

    def diverge(self, t: float, y, reason: str) -> RunResult:
        """The run ends at ``t``: the outputs ``y`` and no controller values."""
        self.rows.append((t, *y, *self._no_control))
        return self.result(t, reason)

    def discard(self, t_next: float, reason: str) -> RunResult:
        """The step to ``t_next`` was discarded: a row of the time only, and the end."""
        self.rows.append((t_next, *self._nothing))
        return self.result(t_next, reason)

    def result(self, diverged_at: float | None = None, reason: str = "") -> RunResult:
        return RunResult(self.rows, diverged_at, reason, self.names)


__all__ = [
    "PLANT_OUTPUTS",
    "RunLog",
    "RunResult",
    "THETA2_LIMIT",
    "TIME",
    "TORQUE",
    "discard_reason",
    "divergence_reason",
    "run_columns",
]
