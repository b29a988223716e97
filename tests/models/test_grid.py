"""The grid's one time rule (furuta_model.grid), against exact rational arithmetic.

Oracle: :class:`fractions.Fraction` of the very floats handed to the rule, so the
distance to the grid is exact; every case lies at least a factor 2 from the tolerance
(clear of the rounding of the rule's own floating-point formula), but for the
documented boundary at 0 s, where the formula is exact.
"""

from __future__ import annotations

import math
from fractions import Fraction

import pytest
from furuta_model import TIME_TOLERANCE, same_step, same_time, whole_steps

STEPS = (0.01, 0.005, 0.035, 0.001, 0.02)
COUNTS = (1, 3, 7, 100, 999, 30_000, 1_000_000)


def _exact_ratio(duration: float, step: float) -> Fraction:
    return Fraction(duration) / Fraction(step)


@pytest.mark.parametrize("step", STEPS)
def test_a_duration_computed_as_k_steps_is_k_whole_steps(step):
    for k in COUNTS:
        for duration in (k * step, sum([step] * k) if k <= 1000 else k * step):
            ratio = _exact_ratio(duration, step)
            # the float duration is off k steps by rounding only, far inside the tolerance
            assert abs(ratio - k) < Fraction(TIME_TOLERANCE) * max(1, k) / 2, (k, step)
            assert whole_steps(duration, step) == k, (k, step, duration)


@pytest.mark.parametrize("step", STEPS)
def test_a_duration_off_the_grid_is_not_whole(step):
    for k in COUNTS:
        for duration in (
            (k + 0.5) * step,
            k * step * (1 + 4 * TIME_TOLERANCE),
            k * step * (1 - 4 * TIME_TOLERANCE),
        ):
            ratio = _exact_ratio(duration, step)
            assert abs(ratio - round(ratio)) > 2 * Fraction(TIME_TOLERANCE) * max(1, k)
            assert whole_steps(duration, step) is None, (k, step, duration)


@pytest.mark.parametrize("grid_time", [0.0, 0.01, 0.5, 1.0, -3.0, 250.0, 1e5])
def test_same_time_is_relative_to_the_larger_of_one_second_and_the_time(grid_time):
    scale = max(1.0, abs(grid_time))
    for factor, same in ((0.5, True), (-0.5, True), (2.0, False), (-2.0, False)):
        t = grid_time + factor * TIME_TOLERANCE * scale
        exact = abs(Fraction(t) - Fraction(grid_time)) <= Fraction(TIME_TOLERANCE) * Fraction(scale)
        assert exact == same and same_time(t, grid_time) == same, (t, grid_time)
    assert same_time(grid_time, grid_time)


def test_the_boundary_at_zero_is_inside_and_nan_is_never_the_same():
    assert same_time(TIME_TOLERANCE, 0.0) and same_time(-TIME_TOLERANCE, 0.0)
    assert not same_time(math.nextafter(TIME_TOLERANCE, 1.0), 0.0)
    assert not same_time(math.nan, 0.0) and not same_time(0.0, math.nan)
    assert not same_step(math.nan, 0.01) and not same_step(0.01, math.nan)


@pytest.mark.parametrize("period", [0.01, 0.005, 1e-4, 2.0])
def test_same_step_is_relative_to_the_period_itself(period):
    for factor, same in ((0.5, True), (-0.5, True), (2.0, False), (-2.0, False)):
        step = period * (1 + factor * TIME_TOLERANCE)
        assert same_step(step, period) == same, (step, period)
    # a period far below 1 s: same_time would take 1e-9 s, 1e-7 of a 0.01 s period
    assert same_time(0.01 + 5e-10, 0.01) and not same_step(0.01 + 5e-10, 0.01)
