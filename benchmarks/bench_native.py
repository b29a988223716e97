"""Benchmark of the native editions against the pythonfmu editions, side by side in one run.

``make bench`` runs it.  It reports

* the plant's ``doStep`` through fmpy (the master's own instance classes,
  :mod:`cosim.fmu`): one 10 ms communication step (two RK4 substeps of 5 ms),
  the torque set before it and the four outputs read after it, and the
  ``doStep`` call alone, per step, for each FMU that is built: the FMI 2.0
  and 3.0 pythonfmu editions and the native ones;
* a 300 s ``python -m cosim run`` (demo scenario, SMC+ANN controller,
  30 000 steps) with each plant FMU, the whole process: interpreter start,
  imports, extraction, the run and its CSV; and its real-time factor
  (simulated time / wall time).

Each figure is the best of ``--repeat`` runs (scheduler noise only adds
time).  ``--json`` prints the figures as one JSON object.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cosim.fmu import Fmu3Instance, FmuInstance, fmi_version

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build"
FMUS = {
    "pythonfmu FMI 2.0": BUILD / "FurutaPendulum.fmu",
    "native FMI 2.0": BUILD / "native" / "FurutaPendulum.fmu",
    "pythonfmu FMI 3.0": BUILD / "fmi3" / "FurutaPendulum.fmu",
    "native FMI 3.0": BUILD / "native" / "fmi3" / "FurutaPendulum.fmu",
}
OUTPUTS = ("theta1", "theta2", "omega1", "omega2")
STEP = 0.01


def _quiet(*_args) -> None:
    pass


def step_cost(fmu: Path, n: int, repeat: int) -> dict:
    """Best wall time per step [s]: set tau + doStep + get outputs, and doStep alone."""
    cls = Fmu3Instance if fmi_version(fmu).startswith("3") else FmuInstance
    best_all = best_step = float("inf")
    for _ in range(repeat):
        with cls(fmu, "bench", log=_quiet) as inst:
            inst.initialize({"theta2_0": 0.1})
            out, tau = inst.port(OUTPUTS), inst.port(("tau",))
            t0 = time.perf_counter()
            for k in range(n):
                tau.set((0.001,))
                inst.do_step(k * STEP, STEP)
                out.get()
            best_all = min(best_all, (time.perf_counter() - t0) / n)
            inst.reset()
            inst.initialize({"theta2_0": 0.1})
            t0 = time.perf_counter()
            for k in range(n):
                inst.do_step(k * STEP, STEP)
            best_step = min(best_step, (time.perf_counter() - t0) / n)
    return {"step_with_io": best_all, "do_step": best_step}


def run_cost(fmu: Path, t_end: float, repeat: int, folder: Path) -> float:
    """Best wall time [s] of a whole ``python -m cosim run`` process of ``t_end`` seconds."""
    command = [
        sys.executable,
        "-m",
        "cosim",
        "run",
        "--preset",
        "demo",
        "--t-end",
        str(t_end),
        "--fmu",
        str(fmu),
        "--out",
        str(folder / "run.csv"),
    ]
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True, cwd=ROOT)
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="steps per doStep figure")
    parser.add_argument("--t-end", type=float, default=300.0, help="simulated time of a run [s]")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)
    built = {name: path for name, path in FMUS.items() if path.is_file()}
    missing = sorted(set(FMUS) - set(built))
    figures = {"steps": args.steps, "t_end": args.t_end, "missing": missing, "step": {}, "run": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name, fmu in built.items():
            figures["step"][name] = step_cost(fmu, args.steps, args.repeat)
            figures["run"][name] = run_cost(fmu, args.t_end, args.repeat, Path(tmp))
    if args.json:
        print(json.dumps(figures))
        return 0
    print(
        f"plant doStep through fmpy, best of {args.repeat} x {args.steps} steps of "
        f"{STEP * 1000:g} ms:"
    )
    for name, f in figures["step"].items():
        print(
            f"  {name:18s}  doStep {f['do_step'] * 1e6:8.2f} us   with set/get "
            f"{f['step_with_io'] * 1e6:8.2f} us"
        )
    print(f"'cosim run' of {args.t_end:g} s (demo, smc-ann), whole process, best of {args.repeat}:")
    for name, wall in figures["run"].items():
        print(f"  {name:18s}  {wall:7.2f} s   real-time factor {args.t_end / wall:7.0f}")
    for version in ("2.0", "3.0"):
        py, nat = f"pythonfmu FMI {version}", f"native FMI {version}"
        if py in figures["step"] and nat in figures["step"]:
            s, r = figures["step"], figures["run"]
            print(
                f"  FMI {version}: doStep native {s[py]['do_step'] / s[nat]['do_step']:.1f}x "
                f"faster; the whole run {r[py] / r[nat]:.2f}x faster"
            )
    for name in missing:
        print(f"  {name}: not built ({FMUS[name]}); run 'make fmu'")
    return 0


if __name__ == "__main__":
    sys.exit(main())
