"""One closed-loop run per controller from Python, and a plot of the pendulum angle.

    .venv/bin/python examples/run_and_plot.py --out results/example_run.png

Runs the demo scenario (theta2(0) = 0.2 rad, +15 % model error) with SMC+ANN
and with the LQR baseline through the project's FMU, prints their metrics and
plots theta2(t) and tau(t).
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")  # files only, no window
import matplotlib.pyplot as plt  # noqa: E402

import cosim  # noqa: E402


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/example_run.png", help="PNG to write")
    parser.add_argument("--t-end", type=float, default=10.0, help="final time [s]")
    args = parser.parse_args(argv)

    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for controller in ("smc-ann", "lqr"):
        scenario = cosim.make_scenario("demo", controller=controller, t_end=args.t_end)
        result = cosim.simulate(scenario)  # the project's build/FurutaPendulum.fmu
        if result.diverged_at is not None:
            print(f"{controller}: diverged at {result.diverged_at} s ({result.reason})")
        metrics = cosim.compute_metrics(result.frame)
        print(
            f"{controller}: settling theta2 {metrics['settling_theta2']} s, "
            f"theta1 {metrics['settling_theta1']} s, "
            f"integral of tau^2 {metrics['int_tau2']:.4g} N2.m2.s"
        )
        frame = result.frame
        top.plot(frame["time"], frame["theta2"], label=controller)
        bottom.plot(frame["time"], frame["tau"], label=controller)
    top.set(ylabel="theta2 [rad]", title="demo scenario")
    bottom.set(xlabel="t [s]", ylabel="tau [N m]")
    top.legend()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
