"""Benchmark of one run: cost per communication step all in, FMU versus in-process, CSV.

``make bench`` runs it.  For a 300 s demo-scenario run (30 000 steps of
10 ms) it reports

* the run as ``python -m cosim run`` does it, through the FMU (fmpy) and
  **including its CSV** (:func:`cosim.simulate`, then
  :func:`cosim.results.write_rows`): wall time per step and real-time factor
  (simulated time / wall time);
* the run without the CSV (:func:`cosim.simulate`) through the FMU and
  through ``--backend python`` (the same slave class in-process), and their
  ratio;
* the same run through the FMI 3.0 plant's Co-Simulation interface (when
  ``build/fmi3/FurutaPendulum.fmu`` is built) and its ratio to FMI 2.0;
* the controller alone;
* the CSV writer (:func:`cosim.results.write_csv` of the run's DataFrame)
  against pandas' own ``to_csv`` of the same frame into the same kind of file,
  per row, and the ratio.

Each figure is the best of ``--repeat`` runs, which filters out scheduler
noise on a shared machine.  ``--json`` prints the figures as one JSON object
(``benchmarks/ab.py`` compares two versions of the code with it).  The script
uses only functions that earlier versions of the project have too.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from cosim.api import simulate as api_simulate
from cosim.config import make_scenario
from cosim.registry import build_controller
from cosim.results import atomic_open, write_csv, write_rows

ROOT = Path(__file__).resolve().parents[1]


def best_of(repeat: int, fn) -> float:
    """Smallest wall time [s] of ``repeat`` calls of ``fn``."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def simulate(scenario, backend: str, fmu: Path | None = None):
    """One run (:func:`cosim.simulate`, whose arguments every version takes in this order)."""
    return api_simulate(scenario, fmu, backend)


def run_to_csv(scenario, out: Path, fmu: Path) -> None:
    """``python -m cosim run``: the run, then its CSV."""
    result = simulate(scenario, "fmu", fmu)
    names = getattr(result, "names", None)
    if names is None:  # before a run carried its columns
        from cosim.loop import COLUMNS as names
    write_rows(result.rows, names, out)


def pandas_csv(frame, path: Path) -> None:
    """The reference writer: the quoted header, then pandas' ``to_csv`` (what
    :func:`cosim.results.write_csv` gives byte for byte), written atomically."""
    with atomic_open(path, newline="") as f:
        f.write(",".join(f'"{c}"' for c in frame.columns) + "\n")
        frame.to_csv(f, header=False, index=False, na_rep="", lineterminator="\n")


def measure(t_end: float, repeat: int, fmu: Path, folder: Path, fmu3: Path | None = None) -> dict:
    """The benchmark's figures (see the module doc) as a dict."""
    scenario = make_scenario("demo", t_end=t_end)
    n = scenario.n_steps
    for backend in ("fmu", "python"):
        result = simulate(scenario, backend, fmu)
        if result.diverged:
            raise RuntimeError(f"benchmark scenario diverged with {backend}")
    out = folder / "run.csv"
    t_all = best_of(repeat, lambda: run_to_csv(scenario, out, fmu))
    t_fmu = best_of(repeat, lambda: simulate(scenario, "fmu", fmu))
    t_py = best_of(repeat, lambda: simulate(scenario, "python"))
    frame = result.frame
    extra = {}
    if fmu3 is not None and fmu3.is_file():
        if not simulate(scenario, "fmu", fmu3).frame.equals(frame):
            raise RuntimeError("FMI 3.0 plant gave another result than FMI 2.0")
        t_fmu3 = best_of(repeat, lambda: simulate(scenario, "fmu", fmu3))
        extra = {"fmi3_us_per_step": t_fmu3 / n * 1e6, "ratio_fmi3_fmi2": t_fmu3 / t_fmu}
    x = tuple(frame.iloc[n // 2][["theta1", "theta2", "omega1", "omega2"]])
    controller = build_controller(scenario)
    t_ctrl = best_of(repeat, lambda: [controller.compute(x) for _ in range(n)])
    t_csv = best_of(repeat, lambda: write_csv(frame, folder / "fast.csv"))
    t_ref = best_of(repeat, lambda: pandas_csv(frame, folder / "pandas.csv"))
    if (folder / "fast.csv").read_bytes() != (folder / "pandas.csv").read_bytes():
        raise RuntimeError("write_csv and pandas' to_csv gave different bytes")
    rows = len(frame)
    return {
        "t_end": t_end,
        "steps": n,
        "repeat": repeat,
        "all_in_us_per_step": t_all / n * 1e6,
        "all_in_real_time": t_end / t_all,
        "fmu_us_per_step": t_fmu / n * 1e6,
        "python_us_per_step": t_py / n * 1e6,
        "ratio_fmu_python": t_fmu / t_py,
        "controller_us_per_step": t_ctrl / n * 1e6,
        "csv_us_per_row": t_csv / rows * 1e6,
        "pandas_csv_us_per_row": t_ref / rows * 1e6,
        "csv_speedup": t_ref / t_csv,
        **extra,
    }


def report(m: dict) -> str:
    return "\n".join(
        [
            f"closed loop, demo scenario, {m['t_end']:g} s simulated = {m['steps']} steps of "
            f"10 ms (best of {m['repeat']})",
            f"  FMU run incl. CSV       {m['all_in_us_per_step']:8.1f} us/step   real-time factor "
            f"{m['all_in_real_time']:6.0f}x   (goal <= 33 us, >= 300x)",
            f"  FMU backend (fmpy)      {m['fmu_us_per_step']:8.1f} us/step",
            *(
                [
                    f"  FMU backend, FMI 3.0 CS {m['fmi3_us_per_step']:8.1f} us/step   "
                    f"(ratio FMI 3.0 / FMI 2.0 {m['ratio_fmi3_fmi2']:.2f})"
                ]
                if "fmi3_us_per_step" in m
                else []
            ),
            f"  python backend          {m['python_us_per_step']:8.1f} us/step",
            f"  ratio FMU / python      {m['ratio_fmu_python']:8.2f}            (goal <= 1.5)",
            f"  controller alone        {m['controller_us_per_step']:8.1f} us/step",
            f"CSV writer, {m['steps'] + 1} rows of 9 numbers",
            f"  write_csv               {m['csv_us_per_row']:8.2f} us/row",
            f"  pandas to_csv           {m['pandas_csv_us_per_row']:8.2f} us/row",
            f"  speed-up                {m['csv_speedup']:8.2f}x"
            "            (goal >= 3x), same bytes",
        ]
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=300.0, help="simulated time [s]")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--fmu", type=Path, default=ROOT / "build" / "FurutaPendulum.fmu")
    parser.add_argument(
        "--fmu3",
        type=Path,
        default=ROOT / "build" / "fmi3" / "FurutaPendulum.fmu",
        help="the FMI 3.0 plant (skipped when missing)",
    )
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-loop-") as tmp:
        try:
            m = measure(args.t_end, args.repeat, args.fmu, Path(tmp), args.fmu3)
        except RuntimeError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
    print(json.dumps(m) if args.json else report(m))
    return 0


if __name__ == "__main__":
    sys.exit(main())
