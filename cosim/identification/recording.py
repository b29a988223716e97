"""A recording of the rig (``time``, ``theta1``, ``theta2``, optionally ``tau``), read and checked.

The CSV may use other column names, signs and offsets (:class:`ColumnMap`);
its samples need not be on the master's grid, only strictly increasing in time.
Every refusal is a :class:`RecordingError` whose one line names the row or the
column.
"""

from __future__ import annotations

import argparse
import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.variables import PLANT, PLANT_OUTPUTS, TORQUE

#: The recording's signals, in this order: time, the plant's two angles (its
#: first outputs, theta1 theta2) and its input tau, optional (0 where absent).
SIGNALS = ("time", *PLANT_OUTPUTS[:2], TORQUE)
#: Signals a recording must have.
REQUIRED = SIGNALS[:3]
#: Unit of each signal.
UNITS = {"time": "s", **{name: PLANT[name].unit for name in SIGNALS[1:]}}


class RecordingError(ValueError):
    """The recording cannot be used (the message names the row or the column)."""


@dataclass(frozen=True)
class ColumnMap:
    """How the CSV's columns become the model's signals.

    ``model = sign * (csv_value + offset)``: the offset is in the recording's
    own reading, added before the sign turns it into the model's convention.

    Attributes
    ----------
    columns : dict
        Signal name -> the CSV's column name (default: the signal's name).
    signs : dict
        Signal name -> +1 or -1 (default +1).
    offsets : dict
        Signal name -> offset added to the CSV's value [unit of the signal].
    """

    columns: dict = field(default_factory=dict)
    signs: dict = field(default_factory=dict)
    offsets: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for what, values in (
            ("column", self.columns),
            ("sign", self.signs),
            ("offset", self.offsets),
        ):
            unknown = sorted(set(values) - set(SIGNALS))
            if unknown:
                raise RecordingError(
                    f"unknown signal {unknown[0]!r} in a {what} mapping; "
                    f"known: {', '.join(SIGNALS)}"
                )
        for name, sign in self.signs.items():
            if sign not in (1, -1, 1.0, -1.0):
                raise RecordingError(f"sign of {name} must be +1 or -1, got {sign!r}")
        for name, offset in self.offsets.items():
            if not (isinstance(offset, (int, float)) and math.isfinite(offset)):
                raise RecordingError(f"offset of {name} must be a finite number, got {offset!r}")
        if "time" in self.signs and self.signs["time"] != 1:
            raise RecordingError("time cannot change sign")

    def column(self, signal: str) -> str:
        return self.columns.get(signal, signal)

    def as_dict(self) -> dict:
        return {
            "columns": {s: self.column(s) for s in SIGNALS},
            "signs": {s: float(self.signs.get(s, 1)) for s in SIGNALS if s != "time"},
            "offsets": {s: float(self.offsets.get(s, 0.0)) for s in SIGNALS},
        }


@dataclass(frozen=True)
class Recording:
    """Samples of the rig in the model's conventions.

    Attributes
    ----------
    time : ndarray
        Sample times [s], strictly increasing.
    theta1, theta2 : ndarray
        Measured base and pendulum angles [rad] (pendulum from upright).
    tau : ndarray
        Torque [N.m] from each sample to the next (zero where the CSV has none).
    has_torque : bool
        The CSV has a torque column.
    source : str
        Where it was read from.
    """

    time: np.ndarray
    theta1: np.ndarray
    theta2: np.ndarray
    tau: np.ndarray
    has_torque: bool
    source: str = ""

    def __len__(self) -> int:
        return len(self.time)

    @property
    def excited(self) -> bool:
        """Some torque acts: the recording can fix the scale of the inertia terms."""
        return bool(np.any(self.tau != 0.0))

    def window(self, t_end: float) -> Recording:
        """The samples up to ``t_end`` [s] (at least two)."""
        n = max(2, int(np.searchsorted(self.time, t_end * (1 + 1e-12), side="right")))
        return Recording(
            self.time[:n],
            self.theta1[:n],
            self.theta2[:n],
            self.tau[:n],
            self.has_torque,
            self.source,
        )


def signal_assignment(kind: str):
    """An argparse ``type`` of ``--column``, ``--sign`` and ``--offset``: ``SIGNAL=VALUE``,
    the value a column name (``kind="column"``) or a number."""

    def convert(text: str):
        name, sep, value = text.partition("=")
        name = name.strip()
        if not sep or name not in SIGNALS:
            raise argparse.ArgumentTypeError(
                f"expected SIGNAL=VALUE with SIGNAL one of {', '.join(SIGNALS)}, got {text!r}"
            )
        if kind == "column":
            if not value.strip():
                raise argparse.ArgumentTypeError(f"empty column name in {text!r}")
            return name, value.strip()
        try:
            return name, float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: {value!r} is not a number") from None

    return convert


def _float(text: str, row: int, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise RecordingError(f"row {row}, column {column!r}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise RecordingError(f"row {row}, column {column!r}: {text.strip()} is not finite")
    return value


def read_recording(path: str | Path, mapping: ColumnMap | None = None) -> Recording:
    """Read and check the CSV at ``path``.

    Rows are counted as a spreadsheet shows them: the header is row 1.

    Raises
    ------
    RecordingError
        If the file is missing or empty, a column is missing, a value is not a
        finite number (NaN included), time does not strictly increase, or
        there are fewer than two samples.
    """
    mapping = mapping or ColumnMap()
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"recording not found: {path}")
    try:
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise RecordingError(f"{path}: empty file, no header row")
            header = [h.strip() for h in header]
            index = {}
            for signal in SIGNALS:
                name = mapping.column(signal)
                if name in header:
                    index[signal] = header.index(name)
                elif signal in REQUIRED or signal in mapping.columns:
                    raise RecordingError(
                        f"{path}: missing column {name!r} ({signal}); columns: {', '.join(header)}"
                    )
            values = {s: [] for s in index}
            for row, cells in enumerate(reader, start=2):
                if not cells or all(not c.strip() for c in cells):
                    continue
                if len(cells) != len(header):
                    raise RecordingError(
                        f"row {row}: {len(cells)} fields, the header has {len(header)}"
                    )
                for signal, i in index.items():
                    values[signal].append(_float(cells[i], row, header[i]))
    except UnicodeDecodeError:
        raise RecordingError(f"{path}: not a text CSV file") from None
    time = np.asarray(values["time"], dtype=float)
    if len(time) < 2:
        raise RecordingError(f"{path}: {len(time)} samples, at least 2 are needed")
    steps = np.diff(time)
    bad = np.flatnonzero(~(steps > 0.0))
    if bad.size:
        k = int(bad[0]) + 1
        raise RecordingError(
            f"row {k + 2}, column {mapping.column('time')!r}: time "
            f"{time[k]!r} s does not increase (previous {time[k - 1]!r} s)"
        )

    def signal(name: str) -> np.ndarray:
        if name not in values:
            return np.zeros_like(time)
        raw = np.asarray(values[name], dtype=float)
        return mapping.signs.get(name, 1) * (raw + mapping.offsets.get(name, 0.0))

    return Recording(
        time + mapping.offsets.get("time", 0.0),
        signal("theta1"),
        signal("theta2"),
        signal("tau"),
        "tau" in values,
        str(path),
    )


__all__ = [
    "ColumnMap",
    "REQUIRED",
    "Recording",
    "RecordingError",
    "SIGNALS",
    "UNITS",
    "read_recording",
    "signal_assignment",
]
