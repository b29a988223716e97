"""The control law's refusal rule (``controllers.law.problem``), called in Python.

The native controller's refusals are generated from this function (its C runs
in the native tests, where a change of the Python shows only after a rebuild);
here the rule itself is checked against what its docstring and ``PROBLEMS``
state: a measured state with any non-finite component is ``NOT_FINITE``; a
state where the sliding surface's input gain M_s is exactly zero is
``SINGULAR`` (the gain that makes it zero is found in
``tests/cosim/test_divergence.py`` from the mass matrix written out there, not
from this module); anywhere else 0, where the law gives a finite torque.
"""

from __future__ import annotations

import math

import pytest
from furuta_model import PendulumParameters

from controllers import ControllerGains
from controllers.law import NOT_FINITE, PROBLEMS, SINGULAR, control, problem

MODEL = PendulumParameters().model_estimate(0.15)
X = (0.0, 0.2, 0.1, -0.3)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("i", range(4))
def test_a_non_finite_component_of_the_state_is_not_finite(i, bad):
    x = list(X)
    x[i] = bad
    assert problem(tuple(x), ControllerGains(), MODEL) == NOT_FINITE


def test_a_zero_input_gain_is_singular():
    from test_divergence import alpha_u_with_zero_input_gain

    theta2 = 0.01
    gains = ControllerGains(alpha_u=alpha_u_with_zero_input_gain(theta2), lambda_u=3.0)
    assert problem((0.0, theta2, 0.0, 0.0), gains, MODEL) == SINGULAR
    # a state away from it has an input gain again
    assert problem((0.0, 0.3, 0.0, 0.0), gains, MODEL) == 0


def test_where_there_is_no_problem_the_law_gives_a_finite_torque():
    gains = ControllerGains()
    assert problem(X, gains, MODEL) == 0
    tau = control(X, (0.0,) * 7, 0, 0.0, 0.01, gains, MODEL)[0]
    assert math.isfinite(tau)


def test_every_code_has_its_message():
    assert set(PROBLEMS) == {NOT_FINITE, SINGULAR} and 0 not in PROBLEMS
