"""Benchmark of the sweep: throughput on 1 and 2 Dask workers, cost per run, 1000 runs.

``make bench`` runs it after ``bench_closed_loop.py``.  All runs are ten-second
closed-loop runs of the demo scenario from theta2(0) in [-0.2, 0.2] rad (every
controller stabilises there, so no run stops early), through the FMU.

It reports

* the throughput [runs/s] of a sweep of ``--runs`` runs on a LocalCluster of
  1 and of 2 workers (cluster start-up excluded, best of ``--repeat``), and
  the scaling 2 workers / 1 worker of each of the ``--repeat`` rounds (the 1-
  and 2-worker sweeps of a round run one after the other): their median and
  range (goal: median >= 1.7 over five rounds on 2 cores);
* the cost of one run: in the sweep (wall time x workers / runs), against the
  single-run loop on a reused FMU instance in this process (the same work
  without Dask) and against ``simulate`` (a fresh FMU instance per run, as
  ``python -m cosim run`` does);
* the wall time of ``--big`` runs on 2 workers, cluster start-up included
  (goal: 1000 runs in <= 20 s).

``--json`` prints the figures as one JSON object (``benchmarks/ab.py``).

It asserts nothing: the numbers depend on the machine and its load; the
CPU that other processes used during each best measurement is printed with it
(on 2 cores, 0.5 of a core taken by someone else costs the 2-worker sweep a
quarter of its speed).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from bench_closed_loop import best_of  # the benchmarks folder is on sys.path

from cosim.api import simulate
from cosim.config import make_scenario
from cosim.studies.sweep import (
    GridAxis,
    SweepSpec,
    cached_plant,
    fmu_digest,
    open_executor,
    release_plants,
    run_outcome,
    run_sweep,
)

ROOT = Path(__file__).resolve().parents[1]
THETA2_RANGE = (-0.2, 0.2)  # [rad]: inside every controller's basin with the demo gains
T_END = 10.0  # [s]


def spec_of(n_runs: int) -> SweepSpec:
    """A sweep of at least ``n_runs`` ten-second runs (a theta2(0) axis x 3 controllers)."""
    n_points = max(1, -(-n_runs // 3))  # at least n_runs
    values = tuple(
        (THETA2_RANGE[0] + (THETA2_RANGE[1] - THETA2_RANGE[0]) * i / max(1, n_points - 1))
        for i in range(n_points)
    )
    return SweepSpec("demo", axes=(GridAxis("theta2_0", values),), t_end=T_END)


def _cpu_seconds() -> tuple[float, float]:
    """(busy CPU time of the whole machine, CPU time of this process and its children) [s]."""
    import psutil

    t = psutil.cpu_times()
    machine = t.user + t.nice + t.system + getattr(t, "irq", 0.0) + getattr(t, "softirq", 0.0)
    ours = 0.0
    me = psutil.Process()
    for proc in (me, *me.children(recursive=True)):
        try:
            c = proc.cpu_times()
            ours += c.user + c.system
        except psutil.NoSuchProcess:
            pass
    return machine, ours


def sweep_once(workers: int, spec: SweepSpec, fmu: Path, folder: Path):
    """(SweepSummary, cores used by other processes meanwhile) of ``spec`` on a new LocalCluster."""
    with open_executor(workers) as executor:
        # Warm-up: the workers import the project and instantiate the FMU once.
        run_sweep(
            SweepSpec("demo", controllers=("smc-sat",), t_end=0.1),
            folder / "warm.csv",
            fmu,
            executor,
            overwrite=True,
            progress=False,
        )
        machine0, ours0 = _cpu_seconds()
        summary = run_sweep(
            spec, folder / f"w{workers}.csv", fmu, executor, overwrite=True, progress=False
        )
        machine1, ours1 = _cpu_seconds()
    other = max(0.0, (machine1 - machine0) - (ours1 - ours0)) / summary.wall_time
    return summary, other


def sweep_rates(spec: SweepSpec, fmu: Path, folder: Path, repeat: int) -> tuple[dict, list]:
    """({workers: (runs/s, wall time [s], stabilised runs, other load [cores])} best of
    ``repeat``, [scaling 2 / 1 workers of each round]).

    The 1- and 2-worker measurements alternate, so that a change of the
    machine's load during the benchmark affects both alike.
    """
    best, scalings = {}, []
    for _ in range(repeat):
        walls = {}
        for workers in (1, 2):
            summary, other = sweep_once(workers, spec, fmu, folder)
            walls[workers] = summary.wall_time
            if workers not in best or summary.wall_time < best[workers][0].wall_time:
                best[workers] = (summary, other)
        scalings.append(walls[1] / walls[2])
    return (
        {
            w: (s.done / s.wall_time, s.wall_time, s.stabilized, other)
            for w, (s, other) in best.items()
        },
        scalings,
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=240, help="runs of the 1- and 2-worker sweeps")
    parser.add_argument("--big", type=int, default=1000, help="runs of the end-to-end sweep")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--fmu", type=Path, default=ROOT / "build" / "FurutaPendulum.fmu")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)

    scenario = make_scenario("demo", t_end=T_END)
    fmu_bytes = args.fmu.read_bytes()
    plant = cached_plant(fmu_digest(fmu_bytes), fmu_bytes)
    try:
        n_single = 10
        t_reused = (
            best_of(args.repeat, lambda: [run_outcome(scenario, plant) for _ in range(n_single)])
            / n_single
        )
    finally:
        release_plants()
    t_fresh = (
        best_of(args.repeat, lambda: [simulate(scenario, args.fmu) for _ in range(n_single)])
        / n_single
    )

    spec = spec_of(args.runs)
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        folder = Path(tmp)
        rates, scalings = sweep_rates(spec, args.fmu, folder, args.repeat)
        big = spec_of(args.big)
        t0 = time.perf_counter()
        with open_executor(2) as executor:
            summary = run_sweep(
                big, folder / "big.csv", args.fmu, executor, overwrite=True, progress=False
            )
        t_big = time.perf_counter() - t0

    per_run = {w: w * wall / spec.n_runs for w, (_, wall, _, _) in rates.items()}
    if args.json:
        print(
            json.dumps(
                {
                    "runs_per_s_1_worker": rates[1][0],
                    "runs_per_s_2_workers": rates[2][0],
                    "scaling_median": statistics.median(scalings),
                    "scaling_min": min(scalings),
                    "scaling_max": max(scalings),
                    "reused_loop_ms": t_reused * 1e3,
                    "simulate_ms": t_fresh * 1e3,
                    "big_runs": float(big.n_runs),
                    "big_wall_s": t_big,
                    "other_cores_1": rates[1][3],
                    "other_cores_2": rates[2][3],
                }
            )
        )
        return 0
    print(
        f"sweep of {spec.n_runs} closed-loop runs of {T_END:g} s (demo scenario, theta2(0) in "
        f"{list(THETA2_RANGE)} rad, 3 controllers), FMU, Dask LocalCluster, best of "
        f"{args.repeat}"
    )
    for w, (rate, wall, stable, other) in rates.items():
        print(
            f"  {w} worker{'s' if w > 1 else ' '}               {rate:8.1f} runs/s   "
            f"{wall:7.2f} s   {w * wall / spec.n_runs * 1e3:6.1f} ms/run/worker   "
            f"(stabilised {stable}/{spec.n_runs}; other processes used {other:.2f} cores)"
        )
    print(
        f"  scaling 2 / 1 workers   {statistics.median(scalings):8.2f}x median of "
        f"{len(scalings)} rounds ({min(scalings):.2f}x to {max(scalings):.2f}x; goal >= 1.7x)"
    )
    print(f"cost of one {T_END:g} s run")
    print(f"  single-run loop, reused FMU instance, no Dask   {t_reused * 1e3:6.1f} ms")
    print(f"  simulate(), fresh FMU instance per run          {t_fresh * 1e3:6.1f} ms")
    for w in (1, 2):
        print(
            f"  in the sweep, {w} worker{'s' if w > 1 else ' '} (wall x workers / runs)    "
            f"{per_run[w] * 1e3:6.1f} ms   ({per_run[w] / t_reused:4.2f}x the reused loop, "
            f"{per_run[w] / t_fresh:4.2f}x simulate())"
        )
    print(
        f"{big.n_runs} runs of {T_END:g} s on 2 workers, cluster start-up included: "
        f"{t_big:6.1f} s ({summary.done / summary.wall_time:.1f} runs/s in the sweep; "
        f"goal <= 20 s for 1000)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
