"""Benchmark of the closed loop: cost per communication step, FMU versus in-process.

``make bench`` runs it.  For a 300 s demo-scenario run (30 000 steps of
10 ms) it reports the wall time per step through the FMU (fmpy) and through
``--backend python`` (the same slave class in-process), their ratio, and the
FMU loop's real-time factor (simulated time / wall time), and the same loop
through the FMI 3.0 plant's Co-Simulation interface beside it (when
``build/fmi3/FurutaPendulum.fmu`` is built).  Each figure is the
best of ``--repeat`` runs, which filters out scheduler noise on a shared machine.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from cosim.config import make_scenario
from cosim.loop import make_controller
from cosim.runner import simulate

ROOT = Path(__file__).resolve().parents[1]


def best_of(repeat: int, fn) -> float:
    """Smallest wall time [s] of ``repeat`` calls of ``fn``."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=300.0, help="simulated time [s]")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--fmu", type=Path, default=ROOT / "build" / "FurutaPendulum.fmu")
    parser.add_argument("--fmu3", type=Path,
                        default=ROOT / "build" / "fmi3" / "FurutaPendulum.fmu",
                        help="the FMI 3.0 plant (skipped when missing)")
    args = parser.parse_args(argv)

    scenario = make_scenario("demo", t_end=args.t_end)
    n = scenario.n_steps
    for backend in ("fmu", "python"):
        result = simulate(scenario, backend, args.fmu)
        if result.diverged:
            print(f"benchmark scenario diverged with {backend}", file=sys.stderr)
            return 1
    t_fmu = best_of(args.repeat, lambda: simulate(scenario, "fmu", args.fmu))
    t_fmu3 = None
    if args.fmu3.is_file():
        if not simulate(scenario, "fmu", args.fmu3).frame.equals(result.frame):
            print("FMI 3.0 plant gave another result than FMI 2.0", file=sys.stderr)
            return 1
        t_fmu3 = best_of(args.repeat, lambda: simulate(scenario, "fmu", args.fmu3))
    t_py = best_of(args.repeat, lambda: simulate(scenario, "python"))
    x = tuple(result.frame.iloc[n // 2][["theta1", "theta2", "omega1", "omega2"]])
    controller = make_controller(scenario)
    t_ctrl = best_of(args.repeat, lambda: [controller.compute(x) for _ in range(n)])

    us = 1e6 / n
    print(f"closed loop, demo scenario, {args.t_end:g} s simulated = {n} steps of "
          f"{scenario.step * 1e3:g} ms (best of {args.repeat})")
    print(f"  FMU backend (fmpy)      {t_fmu * us:8.1f} us/step   {t_fmu:7.3f} s   "
          f"real-time factor {args.t_end / t_fmu:7.0f}x")
    if t_fmu3 is not None:
        print(f"  FMU backend, FMI 3.0 CS {t_fmu3 * us:8.1f} us/step   {t_fmu3:7.3f} s   "
              f"real-time factor {args.t_end / t_fmu3:7.0f}x")
    print(f"  python backend          {t_py * us:8.1f} us/step   {t_py:7.3f} s   "
          f"real-time factor {args.t_end / t_py:7.0f}x")
    print(f"  controller alone        {t_ctrl * us:8.1f} us/step")
    print(f"  ratio FMU / python      {t_fmu / t_py:8.2f}")
    if t_fmu3 is not None:
        print(f"  ratio FMI 3.0 / FMI 2.0 {t_fmu3 / t_fmu:8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
