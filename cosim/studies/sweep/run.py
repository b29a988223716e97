"""``run_sweep``: plan a sweep, run what its file lacks, append the rows as they come."""

from __future__ import annotations

import csv
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from cosim.results import check_writable

from .axes import SweepSpecError
from .execute import batches
from .plan import plan_runs
from .progress import Progress
from .spec import SweepSpec
from .store import _row, _write_atomically, read_finished

#: Seconds between two fsync calls of the output while rows are appended.
FSYNC_INTERVAL = 1.0


@dataclass
class SweepSummary:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    path : Path
    total : int
        Runs of the specification.
    skipped : int
        Runs already in the file (``resume``).
    done : int
        Runs finished now.
    stabilized : int
        Of those, the stabilised ones.
    failed : list of (int, str)
        Runs that failed (plant error, lost workers): not in the file.
    wall_time : float
        Wall time of the runs [s], cluster start-up excluded.
    """

    path: Path
    total: int
    skipped: int = 0
    done: int = 0
    stabilized: int = 0
    failed: list = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def complete(self) -> bool:
        """True when every run of the specification is in the file."""
        return self.skipped + self.done == self.total


def run_sweep(
    spec: SweepSpec,
    out: Path,
    fmu: Path,
    executor,
    *,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    label: str = "sweep",
) -> SweepSummary:
    """Run ``spec`` with ``executor`` (:func:`open_executor`) and write the CSV ``out``.

    Parameters
    ----------
    spec : SweepSpec
    out : Path
        Output CSV.
    fmu : Path
        The plant FMU.
    executor : InlineExecutor or DaskExecutor
    resume : bool
        Keep the runs already in ``out`` (checked against ``spec``), run the others.
    overwrite : bool
        Replace an existing ``out`` (otherwise an existing file needs ``resume``).
    progress : bool
        Show a progress bar on stderr.
    label : str
        Text of the progress bar.

    Raises
    ------
    SweepSpecError
        On an invalid specification or a file that cannot be resumed (nothing
        is written then).
    cosim.results.ResultFileError
        If ``out`` cannot be written.
    """
    out = check_writable(Path(out))
    fmu = Path(fmu)
    if not fmu.is_file():
        raise SweepSpecError(f"FMU not found: {fmu}")
    runs = plan_runs(spec)
    exists = out.is_file() and out.stat().st_size > 0
    if exists and not (resume or overwrite):
        raise SweepSpecError(
            f"{out} exists: pass --resume to continue it or --overwrite to replace it"
        )
    finished = read_finished(out, spec, runs) if exists and resume else {}
    header = spec.columns()
    _write_atomically(out, header, [finished[i] for i in sorted(finished)])
    todo = [r for r in runs if r.index not in finished]
    summary = SweepSummary(out, len(runs), skipped=len(finished))
    fmu_bytes = fmu.read_bytes()
    by_index = {r.index: r for r in todo}
    t0 = time.perf_counter()
    results = executor.run(batches(todo, executor.workers), fmu_bytes) if todo else iter(())
    bar = Progress(len(todo), label, enabled=progress)
    try:
        with open(out, "a", newline="", encoding="utf-8") as f:
            writer = csv.writer(f, lineterminator="\n")
            last_sync = time.monotonic()
            for batch, batch_results, error in results:
                if batch_results is None:
                    summary.failed.extend((index, error) for index, _ in batch)
                    bar.update(len(batch))
                    continue
                n_stable = 0
                for index, outcome, message in batch_results:
                    if outcome is None:
                        summary.failed.append((index, message))
                        continue
                    row = _row(by_index[index], outcome)
                    writer.writerow(row)
                    finished[index] = row
                    summary.done += 1
                    n_stable += outcome["stabilized"]
                f.flush()
                if time.monotonic() - last_sync > FSYNC_INTERVAL:
                    os.fsync(f.fileno())
                    last_sync = time.monotonic()
                summary.stabilized += n_stable
                bar.update(len(batch), stabilized=n_stable)
            f.flush()
            os.fsync(f.fileno())
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: the CLI says how far it got
        exc.sweep_runs = (summary.skipped + summary.done, summary.total, out)
        raise
    finally:
        bar.close()
        if hasattr(results, "close"):
            results.close()  # cancels what is still queued on an interruption
        summary.wall_time = time.perf_counter() - t0
        # Sorted by run index; atomic, so the appended file stays if this fails.
        _write_atomically(out, header, [finished[i] for i in sorted(finished)])
    summary.failed.sort()
    return summary
