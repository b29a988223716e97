"""Compare two versions of the code in one run: a benchmark, alternating the versions.

On a shared machine the load changes from minute to minute, so figures of
two versions taken at different times are not comparable.  This script runs
one benchmark of this folder (``--json`` output) in turns on two source trees
(checkouts of this project, e.g. one made by
``git worktree add /tmp/before <commit>``), with this interpreter and the
tree's packages first on ``PYTHONPATH``; the order alternates each round.
It prints every figure of both versions, the best over the rounds (smallest
time, largest rate).  Example::

    .venv/bin/python benchmarks/ab.py --before /tmp/before --after . --rounds 5 \\
        bench_closed_loop.py --t-end 300 --repeat 1

Both trees run the same FMU (``--fmu`` of the benchmark, default this
checkout's build), unless an argument names ``{tree}``: it is replaced by each
tree's folder, so ``--fmu {tree}/build/FurutaPendulum.fmu`` runs each version
with the FMU it built (the FMU's own code, the slave and its adapter, is part
of what changed).  A tree whose packages live in other folders than this
one's (an older layout) runs with its own virtual environment's interpreter
(``--before-python``), whose editable install maps them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
# Figures where more is better; for all others (times, ratios of times) less is.
LARGER_IS_BETTER = ("real_time", "speedup", "runs_per_s", "scaling")


def run_once(tree: Path, script: str, args: list[str], python: str = sys.executable) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tree), str(tree / "fmu_src" / "embedded"), str(HERE)])
    p = subprocess.run(
        [python, str(HERE / script), "--json", *args], env=env, capture_output=True, text=True
    )
    if p.returncode != 0:
        raise RuntimeError(
            f"{script} on {tree} failed with status {p.returncode}:\n{p.stderr[-3000:]}"
        )
    return json.loads(p.stdout.strip().splitlines()[-1])


def best(name: str, values: list[float]) -> float:
    return max(values) if any(k in name for k in LARGER_IS_BETTER) else min(values)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, required=True, help="source tree of the old version")
    parser.add_argument("--after", type=Path, required=True, help="source tree of the new version")
    parser.add_argument(
        "--before-python",
        default=sys.executable,
        help="the interpreter of the old version (default: this one)",
    )
    parser.add_argument(
        "--after-python",
        default=sys.executable,
        help="the interpreter of the new version (default: this one)",
    )
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument(
        "--raw", type=Path, default=None, help="also write every round's figures to this JSON file"
    )
    parser.add_argument("script", help="benchmark script of this folder")
    parser.add_argument("args", nargs=argparse.REMAINDER, help="its arguments")
    args = parser.parse_args(argv)
    trees = {"before": args.before.resolve(), "after": args.after.resolve()}
    runs = {"before": [], "after": []}
    for r in range(args.rounds):
        for label in ("before", "after") if r % 2 == 0 else ("after", "before"):
            python = args.before_python if label == "before" else args.after_python
            own = [a.replace("{tree}", str(trees[label])) for a in args.args]
            runs[label].append(run_once(trees[label], args.script, own, python))
    names = [k for k, v in runs["after"][0].items() if isinstance(v, float)]
    print(
        f"{args.script} {' '.join(args.args)}: {args.rounds} rounds, alternating; "
        f"best of the rounds"
    )
    print(f"  {'figure':28s} {'before':>12s} {'after':>12s}   after/before")
    for name in names:
        b = best(name, [m[name] for m in runs["before"] if name in m])
        a = best(name, [m[name] for m in runs["after"]])
        print(f"  {name:28s} {b:12.4g} {a:12.4g}   {a / b:8.3f}")
    if args.raw:
        args.raw.write_text(json.dumps(runs, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
