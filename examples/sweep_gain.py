"""A sweep over one gain from Python, and a plot of the success rate against it.

    .venv/bin/python examples/sweep_gain.py --out results/example_sweep.png

For each lambda_u in [1, 5], Monte Carlo samples of independent model errors
of up to 20 % (seed 1), with SMC (sat) and SMC+ANN; a run counts as a success
when it is stabilised (|theta2| < 1 deg during the last second).
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")  # files only, no window
import matplotlib.pyplot as plt  # noqa: E402

import cosim  # noqa: E402


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/example_sweep.png", help="PNG to write")
    parser.add_argument("--points", type=int, default=9, help="values of lambda_u")
    parser.add_argument("--samples", type=int, default=20, help="Monte Carlo samples per value")
    parser.add_argument("--t-end", type=float, default=10.0, help="final time [s]")
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="Dask workers (default: one per core; 0: in this process)",
    )
    args = parser.parse_args(argv)

    rows = cosim.sweep(
        [f"lambda_u=1:5:{args.points}"],
        controllers="smc-sat,smc-ann",
        monte_carlo=args.samples,
        param_error_max=0.2,
        seed=1,
        t_end=args.t_end,
        workers=args.workers,
    )
    rate = rows.groupby(["controller", "lambda_u"])["stabilized"].mean() * 100.0
    print(rate.unstack("controller").to_string(float_format=lambda v: f"{v:.0f} %"))

    fig, ax = plt.subplots(figsize=(7, 4))
    for controller, series in rate.groupby(level="controller"):
        ax.plot(
            series.index.get_level_values("lambda_u"),
            series.to_numpy(),
            marker="o",
            label=controller,
        )
    ax.set(
        xlabel="lambda_u [1]",
        ylabel="stabilised [%]",
        ylim=(-5, 105),
        title=f"{args.samples} samples of model errors up to 20 % per value",
    )
    ax.legend()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
