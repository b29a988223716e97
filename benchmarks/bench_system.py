"""Benchmark of the closed loop at its speed goals, and where the microseconds of a step go.

``make bench`` runs it.  For the 300 s demo experiment (30 000 steps of 10 ms) it reports

* **the single-FMU loop** (``python -m cosim run``: the native plant FMU and the Python
  SMC+ANN controller) with its CSV, start-up excluded: the run and its CSV in this
  process after a first one has read and extracted the FMU (the interpreter's start
  and the imports are ``bench_startup.py``'s), and its real-time factor (simulated
  time / wall time); goal >= 600x;
* **the native closed-loop system through the master** (:func:`cosim.system.run_system`
  of ``build/native/FurutaClosedLoop.ssp``, both FMUs native, its experiment made
  300 s long), with and without its CSV, minus a one-step run (the FMUs' instantiation);
  goal >= 1000x;
* **the step taken apart**, in CPU time: each C call of the system's exchange alone
  (the bound ctypes calls of the master's hot path, in a loop that does nothing else),
  their sum, the rest of the master's step (its Python: the row, the checks, the
  loop), and the CSV per row; for the single-FMU loop the Python controller alone and
  the plant's calls alone.

Each figure is the best of ``--repeat`` runs (scheduler noise only adds time).  On a
shared machine whose other processes take the cores, wall time measures the load too:
the real-time factors are also given from CPU time, which is what a quiet machine's wall
time comes close to.
``--json`` prints the figures as one JSON object (``benchmarks/ab.py``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NATIVE = ROOT / "build" / "native"
T_END = 300.0


def best_of(repeat: int, fn) -> float:
    """Smallest wall time [s] of ``repeat`` calls of ``fn``."""
    return best_of_both(repeat, fn)[0]


def best_of_both(repeat: int, fn) -> tuple[float, float]:
    """Smallest wall time and smallest CPU time (``time.process_time``) [s] of ``repeat``
    calls of ``fn``."""
    walls, cpus = [], []
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return min(walls), min(cpus)


def loop_run(fmu: Path, t_end: float, repeat: int, folder: Path) -> dict:
    """What ``python -m cosim run --preset demo --fmu FMU`` does after its start-up: the
    run (:func:`cosim.simulate`) and its CSV (:func:`cosim.results.write_rows`), in this
    process, the FMU already read and extracted by a first run (the start-up)."""
    from cosim.api import simulate
    from cosim.config import make_scenario
    from cosim.results import write_rows

    scenario = make_scenario("demo", t_end=t_end)

    def run():
        result = simulate(scenario, fmu, "fmu")
        write_rows(result.rows, result.names, folder / "run.csv")

    c0, t0 = time.process_time(), time.perf_counter()
    run()
    first, first_cpu = time.perf_counter() - t0, time.process_time() - c0
    wall, cpu = best_of_both(repeat, run)
    n = scenario.n_steps
    return {
        "loop_first_run_s": first,
        "loop_first_run_cpu_s": first_cpu,
        "loop_us_per_step": wall / n * 1e6,
        "loop_real_time": t_end / wall,
        "loop_cpu_us_per_step": cpu / n * 1e6,
        "loop_real_time_cpu": t_end / cpu,
    }


def loop_parts(fmu: Path, repeat: int, n: int) -> dict:
    """The single-FMU loop's parts: the Python controller alone, the plant's calls alone."""
    from cosim.config import make_scenario
    from cosim.plant import FmuPlant
    from cosim.registry import build_controller

    scenario = make_scenario("demo")
    controller = build_controller(scenario)
    x = (0.01, 0.05, -0.1, 0.2)
    t_ctrl = best_of_both(repeat, lambda: [controller.step(x) for _ in range(n)])[1]
    with FmuPlant(fmu, log=lambda *a: None) as plant:
        plant.initialize(scenario.plant, scenario.initial_state)
        k = [0]

        def steps():
            outputs, do_step = plant.outputs, plant.do_step
            for _ in range(n):
                outputs()
                do_step(k[0] * 0.01, 0.01, 0.0)
                k[0] += 1

        t_plant = best_of_both(repeat, steps)[1]
    return {"loop_controller_us": t_ctrl / n * 1e6, "loop_plant_calls_us": t_plant / n * 1e6}


def system_run(ssp: Path, t_end: float, repeat: int, folder: Path) -> dict:
    """The native system through the master, its experiment ``t_end`` long, and its parts."""
    from cosim.results import write_rows
    from cosim.system import read_ssp, run_system

    desc = read_ssp(ssp, folder)
    fmus = folder / "resources"
    long = dataclasses.replace(desc, stop_time=t_end)
    one = dataclasses.replace(desc, stop_time=desc.step)
    n = round(t_end / desc.step)
    start, start_cpu = best_of_both(repeat, lambda: run_system(one, fmus))
    whole, whole_cpu = best_of_both(repeat, lambda: run_system(long, fmus))
    result = run_system(long, fmus)
    if result.diverged:
        raise RuntimeError(f"the system diverged: {result.reason}")
    csv, csv_cpu = best_of_both(
        repeat, lambda: write_rows(result.rows, result.names, folder / "system.csv")
    )
    run, run_cpu = whole - start, whole_cpu - start_cpu
    figures = {
        "system_startup_s": start,
        "system_us_per_step": run / n * 1e6,
        "system_csv_us_per_row": csv / len(result.rows) * 1e6,
        "system_real_time": t_end / run,
        "system_real_time_with_csv": t_end / (run + csv),
        "system_cpu_us_per_step": run_cpu / n * 1e6,
        "system_real_time_cpu": t_end / run_cpu,
        "system_real_time_with_csv_cpu": t_end / (run_cpu + csv_cpu),
    }
    figures.update(system_calls(desc, fmus, repeat, n))
    figures["system_python_us"] = figures["system_cpu_us_per_step"] - figures["system_calls_us"]
    return figures


def system_calls(desc, fmus: Path, repeat: int, n: int) -> dict:
    """Each C call of the master's Gauss-Seidel exchange and doStep alone, per step [us]."""
    from cosim.fmu import open_instance
    from cosim.system.simulation import _SystemRun

    instances = {
        c.name: open_instance(fmus / c.fmu, c.name, lambda *a: None) for c in desc.components
    }
    try:
        system = _SystemRun(desc, instances, "gauss-seidel")
        for c in desc.components:
            instances[c.name].initialize(c.parameters, desc.start_time)
        before, _ = system._calls(0)
        out = {}
        for call, inst, what in before:
            out[f"call {inst.name} {what}"] = best_of_both(
                repeat, lambda call=call: [call() for _ in range(n)]
            )[1]
        for c in system.order:
            do_step, step_start, inst = instances[c].raw_do_step(desc.step)

            def steps(step_start=step_start, do_step=do_step):
                for k in range(n):
                    step_start.value = k * desc.step
                    do_step()

            # each repeat continues the run where the last ended: the times follow on
            out[f"call {c} doStep"] = best_of_both(1, steps)[1]
    finally:
        for inst in instances.values():
            inst.close()
    figures = {f"{name}_us": t / n * 1e6 for name, t in out.items()}
    figures["system_calls_us"] = sum(figures.values())
    return figures


def report(m: dict) -> str:
    lines = [
        f"closed loop, demo experiment, {m['t_end']:g} s = {m['steps']} steps of 10 ms "
        f"(best of {m['repeat']})"
    ]
    if "loop_real_time" in m:
        lines += [
            f"  cosim run, native plant + Python SMC+ANN, CSV: {m['loop_us_per_step']:6.2f} us/step"
            f"   real-time factor {m['loop_real_time']:6.0f}x   (goal >= 600x; start-up "
            f"excluded)",
            f"    from CPU time:                          {m['loop_cpu_us_per_step']:6.2f} us/step"
            f"   real-time factor {m['loop_real_time_cpu']:6.0f}x",
            f"    CPU: the Python controller alone        {m['loop_controller_us']:6.2f} us/step",
            f"    CPU: the plant's outputs + doStep alone {m['loop_plant_calls_us']:6.2f} us/step",
            f"    CPU: the rest, the loop and the CSV     "
            f"{m['loop_cpu_us_per_step'] - m['loop_controller_us'] - m['loop_plant_calls_us']:6.2f}"
            f" us/step",
        ]
    if "system_real_time" in m:
        lines += [
            f"  native system through the master:         {m['system_us_per_step']:6.2f} us/step"
            f"   real-time factor {m['system_real_time']:6.0f}x   (goal >= 1000x)",
            f"    with its CSV ({m['system_csv_us_per_row']:.2f} us/row)"
            f"{'':19s}real-time factor {m['system_real_time_with_csv']:6.0f}x",
            "    from CPU time:                          "
            f"{m['system_cpu_us_per_step']:6.2f} us/step"
            f"   real-time factor {m['system_real_time_cpu']:6.0f}x, with its CSV "
            f"{m['system_real_time_with_csv_cpu']:.0f}x",
            *(
                f"    CPU: {name[5:-3]:33s}  {value:6.2f} us"
                for name, value in m.items()
                if name.startswith("call ")
            ),
            f"    CPU: the C calls together               {m['system_calls_us']:6.2f} us",
            f"    CPU: the master's Python (row, checks)  {m['system_python_us']:6.2f} us",
        ]
    lines += [f"  {what}: not built ({path}); run 'make fmu'" for what, path in m["missing"]]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=T_END, help="simulated time [s]")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many")
    parser.add_argument(
        "--fmu",
        type=Path,
        default=NATIVE / "FurutaPendulum.fmu",
        help="the plant FMU of the single-FMU loop",
    )
    parser.add_argument(
        "--ssp",
        type=Path,
        default=NATIVE / "FurutaClosedLoop.ssp",
        help="the system of native FMUs",
    )
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)
    n = round(args.t_end / 0.01)
    m = {"t_end": args.t_end, "steps": n, "repeat": args.repeat, "missing": []}
    with tempfile.TemporaryDirectory(prefix="bench-system-") as tmp:
        if args.fmu.is_file():
            m.update(loop_run(args.fmu, args.t_end, args.repeat, Path(tmp)))
            m.update(loop_parts(args.fmu, args.repeat, n))
        else:
            m["missing"].append(("the native plant", str(args.fmu)))
        if args.ssp.is_file():
            try:
                m.update(system_run(args.ssp, args.t_end, args.repeat, Path(tmp)))
            except RuntimeError as exc:
                print(f"error: {exc}", file=sys.stderr)
                return 1
        else:
            m["missing"].append(("the native system", str(args.ssp)))
    print(json.dumps(m) if args.json else report(m))
    return 0


if __name__ == "__main__":
    sys.exit(main())
