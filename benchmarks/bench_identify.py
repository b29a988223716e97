"""Benchmark of ``python -m cosim identify`` on the Lund recording (goal: under a minute, 2 cores).

``make bench`` runs it.  It reports

* one simulation of the recording through the native plant FMU (801 samples,
  40 s: 800 steps of 50 ms, ten RK4 substeps each), best of ``--repeat``;
* the whole fit of docs/identify.md as a process (interpreter start, imports,
  both arm signs through the growing horizons, the Jacobian analysis, FIT.json
  and its figure), with the two arm signs in two processes (the default on
  two cores) and in one (``--workers 1``): its wall time, its CPU time (all
  processes), the fit's own time and its number of simulations, best of
  ``--repeat``.  The machine's load average is printed with them: on a busy
  machine the wall time grows, the CPU time hardly.

``--json`` prints the figures as one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "examples" / "data" / "lund-furuta" / "free_swing.csv"
#: The command of docs/identify.md (and of tests/cosim/test_identify_lund.py).
FLAGS = [
    "--fix",
    "m2=0.035",
    "--start",
    "l1=0.245",
    "--start",
    "l2=0.21",
    "--start",
    "I1=0.0033",
    "--start",
    "I2=0.0023",
    "--start",
    "fc1=0.012",
    "--start",
    "fc2=0.002",
]


def simulation_cost(repeat: int) -> float:
    """Best wall time [s] of one simulation of the whole recording."""
    from furuta_model import PendulumParameters, PendulumState

    from cosim.identification import read_recording
    from cosim.identification.simulate import Simulator
    from cosim.plant import plant_fmu

    rec = read_recording(DATA)
    params = PendulumParameters(
        m2=0.035, l1=0.245, l2=0.21, I1=0.0033, I2=0.0023, fc1=0.012, fc2=0.002
    )
    x0 = PendulumState(0.0, float(rec.theta2[0]), 0.0, 0.0)
    best = float("inf")
    with Simulator(plant_fmu()) as sim:
        for _ in range(repeat):
            t0 = time.perf_counter()
            sim.angles(params, x0, rec.time, rec.tau)
            best = min(best, time.perf_counter() - t0)
    return best


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def fit_cost(repeat: int, workers: int | None) -> dict:
    """Best wall time of the whole ``identify`` process, with its CPU time and fit time."""
    best = None
    extra = [] if workers is None else ["--workers", str(workers)]
    for _ in range(repeat):
        with tempfile.TemporaryDirectory(prefix="bench-identify-") as tmp:
            out = Path(tmp) / "FIT.json"
            cpu0, t0 = _children_cpu(), time.perf_counter()
            proc = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "cosim",
                    "identify",
                    "--data",
                    str(DATA),
                    *FLAGS,
                    *extra,
                    "--out",
                    str(out),
                ],
                capture_output=True,
                text=True,
                check=True,
            )
            wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
            fit = json.loads(out.read_text())
        m = re.search(r"fit in ([0-9.]+) s \((\d+) simulations\)", proc.stdout)
        row = {
            "process_s": wall,
            "cpu_s": cpu,
            "fit_s": float(m.group(1)),
            "simulations": int(m.group(2)),
            "rms_theta1": fit["rms"]["theta1"],
            "rms_theta2": fit["rms"]["theta2"],
            "arm_sign": fit["arm_sign"]["chosen"],
        }
        if best is None or row["process_s"] < best["process_s"]:
            best = row
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    figures = {
        "cores": os.cpu_count(),
        "load_average": os.getloadavg()[0],
        "simulation_s": simulation_cost(5 * args.repeat),
        "two_processes": fit_cost(args.repeat, None),
        "one_process": fit_cost(args.repeat, 1),
    }
    if args.json:
        print(json.dumps(figures))
        return 0
    print(
        f"identify, Lund free swing (801 samples, 40 s), {figures['cores']} cores, "
        f"load average {figures['load_average']:.1f}"
    )
    print(f"  one simulation through the native FMU: {figures['simulation_s'] * 1e3:.1f} ms")
    for key, label in (("two_processes", "arm signs in parallel"), ("one_process", "--workers 1")):
        f = figures[key]
        print(
            f"  the whole fit, {label}: {f['process_s']:.1f} s as a process "
            f"({f['cpu_s']:.1f} s CPU), of it the fit {f['fit_s']:.1f} s "
            f"({f['simulations']} simulations); RMS theta1 {f['rms_theta1']:.4f} rad, "
            f"theta2 {f['rms_theta2']:.4f} rad, arm sign {f['arm_sign']:+d}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
