"""The master algorithm: the closed loop of plant and controller at the communication step.

Gauss-Seidel exchange at t_k = t0 + k h (computed, never accumulated): read
the plant's outputs at t_k, compute the controller's u_k from them, set
``tau`` = u_k and ``doStep(t_k, h)``; ``tau`` is held over [t_k, t_k + h).
One row is logged per communication point k = 0..N.

A run *diverges* at the first t_k where an output is not finite or
|theta2| > pi/2 (the pendulum has fallen below the horizontal), where the
controller signals it (:class:`controllers.ControlDivergence`: the SMC's
input gain M_s vanishes), or when the plant discards the step
that should reach t_k.  That row keeps the measured outputs (none after a
discarded step) and empty controller columns, and the run stops there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from controllers import ControlDivergence

from .config import Scenario
from .registry import build_controller

#: CSV columns, in order: outputs read at t_k, then the controller's values at t_k.
COLUMNS = ("time", "theta1", "theta2", "omega1", "omega2", "tau", "s", "d_hat", "kappa")

#: |theta2| beyond which a run counts as diverged [rad]: below the horizontal.
THETA2_LIMIT = math.pi / 2

_NAN = float("nan")


@dataclass
class RunResult:
    """Outcome of one closed-loop run.

    Attributes
    ----------
    rows : list of tuple
        One tuple of floats per logged communication point, in the order of
        :data:`COLUMNS`.
    diverged_at : float or None
        Time of the divergence row [s], None if the run reached t_end.
    reason : str
        Why it diverged ("" if it did not).
    """

    rows: list
    diverged_at: float | None = None
    reason: str = ""
    _frame: object = field(default=None, init=False, repr=False, compare=False)
    _columns: object = field(default=None, init=False, repr=False, compare=False)

    @property
    def diverged(self) -> bool:
        return self.diverged_at is not None

    @property
    def frame(self):
        """The rows as a pandas DataFrame, columns :data:`COLUMNS` (built on first use).

        Built on demand: pandas costs a third of a second to import, more
        than a ten-second run, and writing the CSV does not need it
        (:func:`cosim.results.write_rows`).
        """
        if self._frame is None:
            import pandas as pd

            self._frame = pd.DataFrame(self.rows, columns=list(COLUMNS))
        return self._frame

    def columns(self) -> dict:
        """The rows as ``{column: numpy float64 array}``, the values of :attr:`frame`
        (built on first use; read-only by convention).

        For the many runs of a sweep: a fraction of the cost of the DataFrame.
        """
        if self._columns is None:
            import numpy as np

            table = np.array(self.rows, dtype=float).reshape(-1, len(COLUMNS))
            self._columns = {c: np.ascontiguousarray(table[:, i])
                             for i, c in enumerate(COLUMNS)}
        return self._columns


def divergence_reason(y) -> str:
    """Why the measured outputs ``y`` = (theta1, theta2, omega1, omega2) end a run ("" if not)."""
    if not all(math.isfinite(v) for v in y):
        return "an output is not finite"
    if abs(y[1]) > THETA2_LIMIT:
        return f"|theta2| = {abs(y[1]):.4g} rad > pi/2"
    return ""


def make_controller(scenario: Scenario):
    """The controller of ``scenario`` (:mod:`controllers.protocol`), with its own plant model."""
    return build_controller(scenario)


def run_closed_loop(scenario: Scenario, plant, start_time: float = 0.0) -> RunResult:
    """Run ``scenario`` with ``plant`` (a :mod:`cosim.plant` driver, not yet initialized).

    Raises
    ------
    cosim.plant.PlantError
        If the plant reports an FMI error (not a discard).
    """
    controller = make_controller(scenario)
    plant.initialize(scenario.plant, scenario.initial_state, start_time)
    h = scenario.step
    n = scenario.n_steps
    rows = []
    append = rows.append
    outputs = plant.outputs
    step = controller.step
    do_step = plant.do_step
    isfinite = math.isfinite
    limit = THETA2_LIMIT
    diverged_at, reason = None, ""
    # The common path of one step is written for speed: every name is local,
    # the checks are inline, one row is one tuple.
    for k in range(n + 1):
        t = start_time + k * h
        y0, y1, y2, y3 = y = outputs()
        if not (isfinite(y0) and isfinite(y1) and isfinite(y2) and isfinite(y3)
                and -limit <= y1 <= limit):
            diverged_at, reason = t, divergence_reason(y)
        else:
            try:
                u = step(y)
            except ControlDivergence as exc:
                diverged_at, reason = t, str(exc)
        if diverged_at is not None:
            append((t, y0, y1, y2, y3, _NAN, _NAN, _NAN, _NAN))
            break
        tau = u.tau
        append((t, y0, y1, y2, y3, tau, u.s, u.d_hat, u.kappa))
        if k == n:
            break
        if not do_step(t, h, tau):
            t_next = start_time + (k + 1) * h
            diverged_at = t_next
            reason = f"the plant discarded the step from t = {t:.10g} s"
            append((t_next, *(_NAN,) * 8))
            break
    return RunResult(rows, diverged_at, reason)
