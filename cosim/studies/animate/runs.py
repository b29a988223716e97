"""Run CSVs as what an animation draws, and the frame times.

A run CSV of the master (:mod:`cosim.results`, columns of :func:`cosim.run_rules.run_columns`)
becomes a :class:`Track`: times and angles, the label, where it diverged.
Frames are the logged rows, not interpolated: frame n shows simulation time
t_n = t_0 + n speed / fps, n = 0..N with N = floor(duration fps / speed)
(duration = the longest run's last logged time minus t_0), by the last row at
or before t_n.  A diverged run (its last row has an empty torque, see
:mod:`cosim.loop`) stops at its divergence row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from furuta_model import TIME_TOLERANCE, PendulumState

from cosim.run_rules import TIME, TORQUE, run_columns

#: The angles the animation draws: the state vector's first two, theta1 and theta2.
ANGLES = PendulumState._fields[:2]

#: Most frames one animation may have (~7 min at 25 fps).
MAX_FRAMES = 10_000

# Frame times n speed / fps and logged times t0 + k h are computed apart; a
# row at a frame's time may differ from it by a few ulp, never by the grid's
# tolerance (furuta_model.TIME_TOLERANCE, taken in seconds).


class AnimationError(ValueError):
    """Bad input of an animation: the message names the file or the option."""


@dataclass(frozen=True)
class Track:
    """One logged run, reduced to what is drawn.

    Attributes
    ----------
    label : str
        Panel title: the CSV's ``controller`` column, ``--label`` or the file stem.
    time : numpy.ndarray
        Logged times [s], strictly increasing.
    theta1, theta2 : numpy.ndarray
        Logged angles [rad]; in a divergence row possibly NaN (nothing measured).
    diverged_at : float or None
        Time of the divergence row [s], None if the run ended normally.
    """

    label: str
    time: np.ndarray
    theta1: np.ndarray
    theta2: np.ndarray
    diverged_at: float | None = None

    def rows_at(self, times: np.ndarray) -> np.ndarray:
        """Index of the row drawn at each of ``times``: the last one logged by then.

        Before the first row the first is drawn; a divergence row without a
        finite angle shows the last row that has one.
        """
        index = np.searchsorted(self.time, times + TIME_TOLERANCE, side="right") - 1
        index = np.clip(index, 0, len(self.time) - 1)
        finite = np.isfinite(self.theta1) & np.isfinite(self.theta2)
        last_finite = np.maximum.accumulate(np.where(finite, np.arange(len(finite)), 0))
        return last_finite[index]


def _parse_number(text: str, path: Path, row: int, column: str) -> float:
    if text == "":
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise AnimationError(
            f"{path}: row {row}, column {column}: {text!r} is not a number"
        ) from None


def read_track(path, label: str | None = None) -> Track:
    """Read a run CSV of the master (:mod:`cosim.results`) into a :class:`Track`.

    Raises
    ------
    AnimationError
        If the file is missing or unreadable, lacks a run's columns, has a
        field that is not a number, times that do not increase, a row other
        than the last without angles or torque.
    """
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise AnimationError(f"run CSV not found: {path}")
    try:
        table = pd.read_csv(path, dtype=str, keep_default_na=False)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise AnimationError(f"{path}: not a run CSV: {reason}") from None
    missing = [c for c in run_columns() if c not in table.columns]
    if missing:
        raise AnimationError(
            f"{path}: not a run CSV of the master: no column {missing[0]!r} "
            f"(expected {' '.join(run_columns())} and the controller's)"
        )
    if table.empty:
        raise AnimationError(f"{path}: the run CSV has no rows")
    values = {
        c: np.array([_parse_number(v, path, i + 1, c) for i, v in enumerate(table[c])])
        for c in (TIME, *ANGLES, TORQUE)
    }
    t = values[TIME]
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise AnimationError(f"{path}: row {bad[0] + 1}: time is not a finite number")
    if np.any(np.diff(t) <= 0):
        row = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 2
        raise AnimationError(f"{path}: row {row}: time does not increase")
    # Only the divergence row, the last, lacks a torque or a measured angle.
    for column in (*ANGLES, TORQUE):
        bad = np.flatnonzero(~np.isfinite(values[column][:-1]))
        if bad.size:
            raise AnimationError(
                f"{path}: row {bad[0] + 1}: {column} is not a finite number "
                f"(only the last row, a divergence, may lack it)"
            )
    diverged = not math.isfinite(values["tau"][-1])
    if not diverged and not (
        math.isfinite(values["theta1"][-1]) and math.isfinite(values["theta2"][-1])
    ):
        raise AnimationError(
            f"{path}: last row: an angle is not a finite number but the "
            f"torque is logged (a divergence row has no torque)"
        )
    if not (math.isfinite(values["theta1"][0]) and math.isfinite(values["theta2"][0])):
        raise AnimationError(f"{path}: row 1: no finite angle to draw")
    if label is None:
        names = set(table["controller"]) - {""} if "controller" in table.columns else set()
        label = names.pop() if len(names) == 1 else path.stem
    return Track(label, t, values["theta1"], values["theta2"], float(t[-1]) if diverged else None)


def frame_times(start: float, end: float, fps: int, speed: float) -> np.ndarray:
    """Simulation times of the frames [s]: start + n speed / fps, n = 0..N.

    N = floor((end - start) fps / speed): the first frame at ``start``, the
    last at or before ``end``.
    """
    count = math.floor((end - start) * fps / speed + TIME_TOLERANCE) + 1
    if count > MAX_FRAMES:
        raise AnimationError(
            f"{count} frames at --fps {fps} and --speed {speed:g}; at most "
            f"{MAX_FRAMES} (raise --speed or lower --fps)"
        )
    return start + np.arange(count) * (speed / fps)
