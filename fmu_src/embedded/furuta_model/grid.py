"""The communication grid's one time rule: when two times are the same grid time.

Every edition and the master compare times with it: a slave its
``currentCommunicationPoint`` with its own time, the controller a step with its
sampling period, the master a duration with a whole number of steps, the
integrator a step with a whole number of substeps.

Why 1e-9 relative: a master that computes t_k = t0 + k h (or keeps time in
integer nanoseconds) is a few ulp (~1e-16 relative) off t_{k-1} + h, while a
skipped or repeated step is off by a whole step; 1e-9 is far from both.

Standard library only (embedded in the FMUs).
"""

from __future__ import annotations

#: Two times within this relative tolerance are the same grid time [1].
TIME_TOLERANCE = 1e-9


def same_time(t: float, grid_time: float) -> bool:
    """True if ``t`` [s] is ``grid_time`` [s]: within TIME_TOLERANCE x max(1 s, |grid_time|)."""
    return abs(t - grid_time) <= TIME_TOLERANCE * max(1.0, abs(grid_time))


def same_step(step: float, period: float) -> bool:
    """True if the step ``step`` [s] is the sampling period ``period`` [s] (> 0), within
    TIME_TOLERANCE of the period itself (a period is far below 1 s)."""
    return abs(step - period) <= TIME_TOLERANCE * period


def whole_steps(duration: float, step: float) -> int | None:
    """The number of steps ``step`` [s] in ``duration`` [s]; None if it is not whole.

    duration / step computed in floating point differs from an integer by a few
    ulp, a real mismatch by far more than TIME_TOLERANCE.
    """
    ratio = duration / step
    n = round(ratio)
    return n if abs(ratio - n) <= TIME_TOLERANCE * max(1.0, ratio) else None


__all__ = ["TIME_TOLERANCE", "same_step", "same_time", "whole_steps"]
