"""Robustness study of the swing-up preset: model-error draws x initial states, in process.

Each run is the preset of :mod:`cosim.swingup` (15 s, torque limit 0.3 N.m,
Coulomb friction, 2048-count encoders) with the controller's model drawn
from independent relative errors of m2 l1 l2 I1 I2, uniform in
[-0.15, 0.15] (numpy ``default_rng(--seed)``, ``--draws`` draws), from each of
:data:`cosim.swingup.STUDY_INITIAL_STATES` (hanging at rest, +-0.05 rad off,
+-0.1 rad/s).  It reports the success rate (|wrap(theta2)| < 0.02 rad over
the last 2 s), the time to the first catch (median, max), the peak arm
excursion |theta1 - theta1(0)|, the peak torque, the reversals of the swing
before the catch, and every failure with its draw.

``--swings`` instead shows what the torque limit means: from hanging at
rest, with the torque at its limit in the pumping direction all the time,
the reversals of the swing before the pendulum first comes within 0.05 rad
of upright, for several limits (0 reversals: up in one go).

Reproduces the README's figures::

    .venv/bin/python benchmarks/swingup_study.py --draws 20 --seed 2024

``--json`` prints the figures as one JSON object.  Numbers are the same on
every run (no timing, fixed seeds).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys

from cosim.swingup import (STUDY_INITIAL_STATES, SWINGUP_PRESET, model_error_draws,
                           run_swingup, swingup_metrics)
from furuta_model import advance

#: Torque limits of ``--swings`` [N.m].
SWING_TORQUES = (0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0)


def study(draws: int, seed: int, bound: float = 0.15) -> dict:
    """The figures of the robustness study (module docstring)."""
    runs = []
    for i, errors in enumerate(model_error_draws(draws, seed, bound)):
        model = SWINGUP_PRESET.model(**errors)
        for j, x0 in enumerate(STUDY_INITIAL_STATES):
            m = swingup_metrics(run_swingup(SWINGUP_PRESET, model, x0))
            runs.append({"draw": i, "initial_state": j, "errors": errors, **m._asdict()})
    ok = [r for r in runs if r["success"]]
    catch = [r["catch_time"] for r in ok]
    return {
        "seed": seed, "draws": draws, "runs": len(runs), "successes": len(ok),
        "success_rate": len(ok) / len(runs),
        "catch_time_median": statistics.median(catch) if catch else math.nan,
        "catch_time_max": max(catch) if catch else math.nan,
        "theta1_excursion_median": statistics.median(r["theta1_excursion"] for r in runs),
        "theta1_excursion_max": max(r["theta1_excursion"] for r in runs),
        "peak_torque": max(r["peak_torque"] for r in runs),
        "reversals_min": min(r["reversals"] for r in ok) if ok else None,
        "reversals_median": statistics.median(r["reversals"] for r in ok) if ok else None,
        "runs_with_one_catch": sum(1 for r in ok if r["catches"] == 1),
        "failures": [r for r in runs if not r["success"]],
    }


def reversals_to_upright(tau_max: float, t_end: float = 20.0, near: float = 0.05):
    """Reversals of the swing before |wrap(theta2)| < ``near``, pumping at +-tau_max from rest.

    The plant of the preset with its limit set to ``tau_max``; the torque is
    -tau_max sgn(omega2 cos theta2) (the swing-up's sign far below E_up),
    held over each communication step.  None if it never gets there.
    """
    plant = SWINGUP_PRESET.plant.with_values(tau_max=tau_max)
    h = SWINGUP_PRESET.step
    x, reversals = tuple(SWINGUP_PRESET.initial_state), 0
    for k in range(round(t_end / h)):
        tau = -tau_max if x[3] * math.cos(x[1]) >= 0.0 else tau_max
        nxt = advance(x, tau, plant, h)
        reversals += nxt[3] * x[3] < 0.0
        x = nxt
        if abs(math.remainder(x[1], 2.0 * math.pi)) < near:
            return reversals, (k + 1) * h
    return None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=20, help="model-error draws (default 20)")
    parser.add_argument("--seed", type=int, default=2024, help="seed of the draws (default 2024)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--swings", action="store_true",
                        help="reversals before upright by torque limit, instead of the study")
    args = parser.parse_args(argv)
    if args.draws < 1:
        print("swingup_study: --draws must be >= 1", file=sys.stderr)
        return 2
    if args.swings:
        table = {tau: reversals_to_upright(tau) for tau in SWING_TORQUES}
        if args.json:
            print(json.dumps({str(k): v for k, v in table.items()}))
        else:
            for tau, got in table.items():
                text = "never within 20 s" if got is None else \
                    f"{got[0]} reversals, upright at {got[1]:.2f} s"
                print(f"tau_max = {tau:4.2f} N.m: {text}")
        return 0
    figures = study(args.draws, args.seed)
    if args.json:
        print(json.dumps(figures))
        return 0
    print(f"swing-up preset, {figures['runs']} runs ({args.draws} model-error draws, seed "
          f"{args.seed}, x {len(STUDY_INITIAL_STATES)} initial states)")
    print(f"  success          {figures['successes']}/{figures['runs']} "
          f"({100 * figures['success_rate']:.0f} %), {figures['runs_with_one_catch']} at the "
          f"first catch")
    print(f"  time to catch    median {figures['catch_time_median']:.2f} s, "
          f"max {figures['catch_time_max']:.2f} s")
    print(f"  arm excursion    median {figures['theta1_excursion_median']:.2f} rad, "
          f"max {figures['theta1_excursion_max']:.2f} rad")
    print(f"  peak torque      {figures['peak_torque']:.3f} N.m "
          f"(limit {SWINGUP_PRESET.plant.tau_max} N.m)")
    print(f"  reversals        min {figures['reversals_min']}, "
          f"median {figures['reversals_median']} before the catch")
    for r in figures["failures"]:
        errors = ", ".join(f"{k} {v:+.3f}" for k, v in r["errors"].items())
        print(f"  failed: draw {r['draw']} ({errors}), initial state {r['initial_state']}, "
              f"{r['catches']} catches")
    return 0


if __name__ == "__main__":
    sys.exit(main())
