"""Benchmark of start-up: ``python -m cosim run`` of a 0.01 s scenario, the whole process.

``make bench`` runs it.  One communication step takes microseconds, so the
wall time of the process is what a user waits for before any run: the
interpreter, the imports of the ``run`` path, reading and extracting the
FMU, instantiating it, the run and its CSV.  It reports the best of
``--repeat`` processes (scheduler noise only adds time) and the median.
``--json`` prints the figures as one JSON object (``benchmarks/ab.py``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def measure(repeat: int, fmu: Path, folder: Path) -> dict:
    """{best, median} wall time [s] of ``repeat`` processes of a 0.01 s ``run``."""
    command = [
        sys.executable,
        "-m",
        "cosim",
        "run",
        "--t-end",
        "0.01",
        "--fmu",
        str(fmu),
        "--out",
        str(folder / "startup.csv"),
    ]
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(command, check=True, cwd=folder)
        times.append(time.perf_counter() - t0)
    return {
        "repeat": repeat,
        "startup_best_s": min(times),
        "startup_median_s": statistics.median(times),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--fmu", type=Path, default=ROOT / "build" / "FurutaPendulum.fmu")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-startup-") as tmp:
        m = measure(args.repeat, args.fmu.resolve(), Path(tmp))
    if args.json:
        print(json.dumps(m))
    else:
        print(
            f"start-up: python -m cosim run of a 0.01 s scenario, whole process "
            f"({m['repeat']} processes)"
        )
        print(
            f"  best {m['startup_best_s']:6.3f} s   median {m['startup_median_s']:6.3f} s   "
            f"(goal <= 0.35 s)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
