"""The plant's refusal rules (``furuta_fmus.FurutaPendulum.model``) and the framework's
step rule (``furuta_fmi.lifecycle``), called directly.

The slaves of both FMI versions take their refusals from these functions;
the in-process tests compare whole slaves with their FMUs.  Here the rules
themselves are checked at their boundaries, against the README's words: a
communication point equals the FMU's time within 1e-9 relative (of the
larger of 1 s and the time), a step size is finite and > 0 and needs at
most 1 000 000 internal steps of 5 ms (5000 s exactly is accepted: running
it would take a million RK4 steps, so that case is checked here only), a
torque is finite; the setup reads every parameter and initial state by name.
"""

from __future__ import annotations

import math

import pytest
from furuta_fmi.lifecycle import NOT_INITIALIZED, time_problem
from furuta_fmus.FurutaPendulum.model import MAX_SUBSTEPS_PER_STEP, read_setup, step_problem
from furuta_model import (
    TIME_TOLERANCE,
    ParameterError,
    PendulumParameters,
    PendulumState,
    parameter_names,
)


def test_the_documented_constants():
    assert TIME_TOLERANCE == 1e-9
    assert MAX_SUBSTEPS_PER_STEP == 1_000_000
    assert NOT_INITIALIZED == "not initialized"


@pytest.mark.parametrize("own", [0.0, 0.5, 1.0, 250.0, -3.0])
def test_a_communication_point_within_the_tolerance_is_the_fmus_time(own):
    scale = max(1.0, abs(own))
    # Just inside (0.999 of the tolerance: clear of rounding of the test's own sum).
    for point in (own, own + 0.999e-9 * scale, own - 0.999e-9 * scale):
        assert time_problem(point, own) == "", point
    for point in (own + 1.001e-9 * scale, own - 1.001e-9 * scale, own + 0.01):
        assert time_problem(point, own) == (
            f"currentCommunicationPoint {point!r} s is not the FMU's time {own!r} s "
            f"(steps must be contiguous)"
        )


def test_a_point_exactly_at_the_tolerance_is_accepted():
    # 1e-9 s off at 0 s is exactly TIME_TOLERANCE * 1 s: "within" includes it.
    assert time_problem(1e-9, 0.0) == ""
    assert time_problem(-1e-9, 0.0) == ""
    assert time_problem(math.nextafter(1e-9, 1.0), 0.0) != ""


def test_the_tolerance_is_relative_to_the_larger_of_one_second_and_the_time():
    # At 1000 s, 5e-7 s is 0.5e-9 relative: inside; at 0 s it is far outside.
    assert time_problem(1000.0 + 5e-7, 1000.0) == ""
    assert time_problem(5e-7, 0.0) != ""
    # Below 1 s the scale stays 1 s: 0.9e-9 s off at t = 1e-3 s is accepted.
    assert time_problem(1e-3 + 0.9e-9, 1e-3) == ""
    assert time_problem(1e-3 + 1.1e-9, 1e-3) != ""


@pytest.mark.parametrize("h", [0.0, -0.01, -math.inf, math.inf, math.nan])
def test_a_step_size_not_finite_and_positive_is_refused(h):
    assert step_problem(0.0, h, 0.0, 0.0) == (
        f"communication step size must be finite and > 0, got {h!r}"
    )


def test_the_largest_step_size_is_a_million_internal_steps():
    largest = MAX_SUBSTEPS_PER_STEP * 0.005
    assert largest == 5000.0
    assert step_problem(0.0, largest, 0.0, 0.0) == ""
    too_large = math.nextafter(largest, math.inf)
    assert step_problem(0.0, too_large, 0.0, 0.0) == (
        f"communication step size {too_large!r} s needs more than 1000000 internal steps of 0.005 s"
    )
    assert step_problem(0.0, 5e-324, 0.0, 0.0) == ""  # the smallest positive step


def test_the_checks_come_in_order_step_size_time_torque():
    assert step_problem(1.0, 0.0, 0.0, math.nan).startswith("communication step size must")
    assert step_problem(1.0, 1e9, 0.0, math.nan).startswith("communication step size 1000000000.0")
    assert step_problem(1.0, 0.01, 0.0, math.nan).startswith("currentCommunicationPoint 1.0 s")
    assert step_problem(0.0, 0.01, 0.0, math.nan) == "input tau must be finite, got nan"


@pytest.mark.parametrize("tau", [math.inf, -math.inf, math.nan])
def test_a_non_finite_torque_is_refused(tau):
    assert step_problem(0.5, 0.01, 0.5, tau) == f"input tau must be finite, got {tau!r}"
    assert step_problem(0.5, 0.01, 0.5, 1e300) == ""  # finite: the step may diverge


def _values(**overrides):
    values = {n: getattr(PendulumParameters(), n) for n in parameter_names()}
    values.update(theta1_0=0.1, theta2_0=-0.2, omega1_0=0.3, omega2_0=-0.4)
    values.update(overrides)
    return values.__getitem__


def test_the_setup_reads_every_parameter_and_initial_state_by_name():
    params, x0 = read_setup(_values(m2=0.5, c2=0.0))
    assert params == PendulumParameters(m2=0.5, c2=0.0)
    assert x0 == PendulumState(0.1, -0.2, 0.3, -0.4)
    assert all(type(v) is float for v in x0)


@pytest.mark.parametrize(
    "name,value,needle",
    [
        ("l2", -1.0, "parameter l2"),
        ("g", math.inf, "parameter g must be finite"),
        ("omega2_0", math.nan, "initial state omega2 must be a finite number"),
    ],
)
def test_the_setup_names_the_first_value_out_of_range(name, value, needle):
    with pytest.raises(ParameterError, match=needle):
        read_setup(_values(**{name: value}))
