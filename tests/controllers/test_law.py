"""The control law's refusal rule (``controllers.law.problem``), called in Python.

The native controller's refusals are generated from this function (its C runs
in the native tests, where a change of the Python shows only after a rebuild);
here the rule itself is checked against what its docstring and ``PROBLEMS``
state: a measured state with any non-finite component is ``NOT_FINITE``; a
state where the sliding surface's input gain M_s is exactly zero is
``SINGULAR`` (the gain that makes it zero is found in
``tests/cosim/test_divergence.py`` from the mass matrix written out there, not
from this module); a finite state so large that the law's arithmetic overflows
is ``OUTPUT_NOT_FINITE``; anywhere else 0, where the law gives a finite torque.
"""

from __future__ import annotations

import math

import pytest
from furuta_model import PendulumParameters

from controllers import ControllerGains
from controllers.law import (
    ANN,
    NOT_FINITE,
    OUTPUT_NOT_FINITE,
    OUTPUTS,
    PROBLEMS,
    SAT,
    SINGULAR,
    control,
    finite_outputs,
    problem,
)

MODEL = PendulumParameters().model_estimate(0.15)
X = (0.0, 0.2, 0.1, -0.3)
#: control's arguments between the state and the gains: the weights, the variant
#: (SMC+ANN), theta1_ref, the sampling period.
LAW = ((0.0,) * 7, ANN, 0.0, 0.01)
GAINS = ControllerGains()


def rule(x, gains=GAINS):
    return problem(tuple(x), *LAW, gains, MODEL)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("i", range(4))
def test_a_non_finite_component_of_the_state_is_not_finite(i, bad):
    x = list(X)
    x[i] = bad
    assert rule(x) == NOT_FINITE


def test_a_zero_input_gain_is_singular():
    from test_divergence import alpha_u_with_zero_input_gain

    theta2 = 0.01
    gains = ControllerGains(alpha_u=alpha_u_with_zero_input_gain(theta2), lambda_u=3.0)
    assert rule((0.0, theta2, 0.0, 0.0), gains) == SINGULAR
    # a state away from it has an input gain again
    assert rule((0.0, 0.3, 0.0, 0.0), gains) == 0


def test_where_there_is_no_problem_the_law_gives_a_finite_torque():
    gains = ControllerGains()
    assert rule(X, gains) == 0
    tau = control(X, *LAW, gains, MODEL)[0]
    assert math.isfinite(tau)


def test_a_finite_state_where_the_law_overflows_has_no_output():
    x = (0.0, 0.2, 1e200, 0.0)
    assert rule(x) == OUTPUT_NOT_FINITE
    assert not math.isfinite(control(x, *LAW, ControllerGains(), MODEL)[0])


def test_every_code_has_its_message():
    assert set(PROBLEMS) == {NOT_FINITE, SINGULAR, OUTPUT_NOT_FINITE} and 0 not in PROBLEMS


@pytest.mark.parametrize("i", range(5))
def test_the_outputs_are_finite_unless_tau_s_d_hat_or_kappa_is_not(i):
    """finite_outputs looks at tau, s, d_hat and kappa (OUTPUTS[:4]); M_s (OUTPUTS[4]) is
    the singular rule's, and a weight cannot be infinite while d_hat is finite."""
    out = [0.5, 0.1, 0.2, 0.3, 2.0, *(0.0,) * 7]
    assert finite_outputs(tuple(out))
    out[i] = math.inf
    assert finite_outputs(tuple(out)) is (OUTPUTS[i] == "m_s")


def test_the_rule_follows_the_variant_given():
    """Weights so large that the RBF network's output overflows: no output for SMC+ANN,
    whose d_hat they make, and a finite torque for SMC-sat, which has no network."""
    weights = (1e308,) * 7
    x = (0.0, 0.0, 0.0, 0.0)  # s = 0: the three central units are active
    assert problem(x, weights, ANN, 0.0, 0.01, GAINS, MODEL) == OUTPUT_NOT_FINITE
    assert problem(x, weights, SAT, 0.0, 0.01, GAINS, MODEL) == 0
    assert math.isfinite(control(x, weights, SAT, 0.0, 0.01, GAINS, MODEL)[0])
