"""The sweep's CSV file: its rows, its atomic rewrite, and reading it back to resume.

Output CSV
----------
One row per run, ``run`` first, then the resolved scenario (``controller``;
with Monte Carlo ``sample`` and ``param_error_max``; the initial state,
``theta1_ref``, ``param_error``, the gains, ``t_end``, ``step``, ``plant.*``
and the effective ``model_error.*`` of each uncertain parameter), then the
outcome: ``stabilized`` (1 when the run did not diverge and |theta2| < 1 deg
during the last :data:`~cosim.studies.sweep.execute.STABILIZED_WINDOW` s),
``diverged_at`` [s] (empty if none), and the metrics of
:func:`cosim.studies.metrics.compute_metrics`
(``settling_theta1`` and ``settling_theta2`` empty if never).  Numbers are in
shortest round-trip form.

Finished rows are appended and flushed as they return from the workers
(fsync at most every :data:`~cosim.studies.sweep.run.FSYNC_INTERVAL` s; runs
travel in batches of about 0.25 s of computation, so an interruption costs at
most that much work per worker, never a row already written); at the end, or
on an interruption, the file is rewritten sorted by run index through a temporary file
and a rename, so an interruption at any moment leaves every finished run in the file.  A row cut
by a kill (no final newline) is not a finished run and is dropped on resume.
Because every row carries its whole scenario, ``resume`` checks each row
against the run of the same index and refuses a file made by another
specification.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from cosim.results import atomic_open

from .axes import SweepSpecError
from .plan import PlannedRun
from .spec import OUTCOME_COLUMNS, SweepSpec


def _format(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return value
    value = float(value)
    # NaN (no value) is an empty field; an infinity is a value (the plant's default
    # tau_max, no torque limit) and is written as pandas writes it, "inf".
    return "" if math.isnan(value) else repr(value)


def _row(run: PlannedRun, outcome: dict) -> list[str]:
    return [
        str(run.index),
        *map(_format, run.settings),
        *(_format(outcome[c]) for c in OUTCOME_COLUMNS),
    ]


def _write_atomically(path: Path, header, rows) -> None:
    with atomic_open(path, newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def _same_value(planned, text: str) -> bool:
    if planned is None or (isinstance(planned, float) and math.isnan(planned)):
        return text == ""  # a parameter the run's controller lacks, or written as empty
    if isinstance(planned, str):
        return planned == text
    try:
        return float(text) == float(planned)
    except ValueError:
        return False


def _check_outcome(fields: list[str]) -> bool:
    if fields[0] not in ("0", "1"):
        return False
    for text in fields[1:]:
        if text:
            try:
                float(text)
            except ValueError:
                return False
    return True


def read_finished(path: Path, spec: SweepSpec, runs: list[PlannedRun]) -> dict[int, list[str]]:
    """The finished rows of ``path`` by run index, checked against ``spec``.

    A last line without its newline (cut by a kill) is not a finished run and
    is left out.

    Raises
    ------
    SweepSpecError
        If the file's columns, or the scenario of any of its rows, differ
        from the run of the same index of ``spec``, or a row is malformed.
    """
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines.pop()
    reader = csv.reader(lines)
    header = next(reader, None)
    if header is None:
        return {}
    columns = list(spec.columns())
    fix = "the specification differs (use another --out, or --overwrite)"
    if header != columns:
        extra = sorted(set(header) - set(columns))
        missing = sorted(set(columns) - set(header))
        detail = (f"extra {', '.join(extra)}" if extra else "") + (
            "; " if extra and missing else ""
        ) + (f"missing {', '.join(missing)}" if missing else "") or "their order"
        raise SweepSpecError(f"cannot resume {path}: its columns differ ({detail}); {fix}")
    n_settings = len(spec.scenario_columns())
    rows: dict[int, list[str]] = {}
    for lineno, fields in enumerate(reader, start=2):
        if len(fields) != len(columns):
            raise SweepSpecError(
                f"cannot resume {path}: line {lineno} has {len(fields)} "
                f"fields, expected {len(columns)}"
            )
        try:
            index = int(fields[0])
        except ValueError:
            raise SweepSpecError(
                f"cannot resume {path}: line {lineno}: run {fields[0]!r} is not a run index"
            ) from None
        if not 0 <= index < len(runs):
            raise SweepSpecError(
                f"cannot resume {path}: it has run {index}, this sweep has "
                f"runs 0..{len(runs) - 1}; {fix}"
            )
        planned = runs[index].settings
        for name, value, text in zip(columns[1:], planned, fields[1 : 1 + n_settings]):
            if not _same_value(value, text):
                raise SweepSpecError(
                    f"cannot resume {path}: run {index} has {name} = {text}, "
                    f"this sweep gives {_format(value)}; {fix}"
                )
        if not _check_outcome(fields[1 + n_settings :]):
            raise SweepSpecError(f"cannot resume {path}: line {lineno} has a malformed outcome")
        if index in rows and rows[index] != fields:
            raise SweepSpecError(f"cannot resume {path}: run {index} appears twice, differently")
        rows[index] = fields
    return rows
