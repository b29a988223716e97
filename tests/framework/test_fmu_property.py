"""Property test of the FMU boundary: random (also invalid) input through fmpy.

For random parameters, initial states, torques, step sizes and call orders,
valid and invalid:

* the host process never crashes (it runs this test);
* every refusal is a :class:`cosim.plant.PlantError` whose text, logged by
  the FMU at status ``error``, names the problem;
* every accepted step equals the in-process model (furuta_model.advance),
  the oracle, to the last bit;
* a step whose state would become non-finite is discarded with the state kept.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from cosim.plant import FmuPlant, PlantError
from furuta_model import (ParameterError, PendulumParameters, PendulumState, advance,
                          parameter_info, parameter_names)

# Same code in the same interpreter: bit-equal; 1e-12 is the bound.
SAME_CODE_RTOL = 1e-12
BAD_NUMBERS = (0.0, -1.0, math.nan, math.inf, -math.inf)


def _parameter(name):
    default = parameter_info(name)["default"]
    valid = st.floats(0.5 * default, 2.0 * default) if default > 0 else st.floats(0.0, 0.01)
    return st.one_of(valid, valid, valid, valid, st.sampled_from(BAD_NUMBERS))


parameters = st.fixed_dictionaries({name: _parameter(name) for name in parameter_names()})
_state_value = st.one_of(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),
                         st.sampled_from((math.nan, math.inf)))
states = st.tuples(_state_value, _state_value, _state_value, _state_value)
step_call = st.tuples(
    st.sampled_from(("on time", "on time", "on time", "on time", "late", "early")),
    st.one_of(st.floats(1e-4, 0.05), st.floats(1e-4, 0.05), st.floats(1e-4, 0.05),
              st.sampled_from((0.0, -0.01, math.nan, math.inf))),
    st.one_of(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),
              st.sampled_from((math.nan, math.inf, 1e300))),
)


def _expected_refusal(values: dict, x0) -> str | None:
    """The word the FMU's refusal of this initialization must contain, or None."""
    try:
        PendulumParameters(**values)
    except ParameterError as exc:
        return str(exc).split()[1]  # "parameter NAME ...": the first invalid field
    for name, v in zip(PendulumState._fields, x0):
        if not math.isfinite(v):
            return name
    return None


@seed(20261213)
@settings(max_examples=150, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(values=parameters, x0=states, calls=st.lists(step_call, max_size=12))
def test_fmu_boundary(plant_fmu, values, x0, calls):
    messages = []
    log = lambda inst, status, cat, msg: messages.append((status, msg))  # noqa: E731
    params = PendulumParameters.__new__(PendulumParameters)  # unchecked, like an importer's
    for name, v in values.items():
        object.__setattr__(params, name, v)
    refusal = _expected_refusal(values, x0)
    with FmuPlant(plant_fmu, log=log) as plant:
        if refusal is not None:
            with pytest.raises(PlantError, match=refusal):
                plant.initialize(params, PendulumState(*x0))
            assert any(s == "error" and refusal in m for s, m in messages), messages
            with pytest.raises(PlantError, match="initialization refused"):
                plant.do_step(0.0, 0.01, 0.0)
            return
        plant.initialize(params, PendulumState(*x0))
        model = PendulumParameters(**values)
        x, t = tuple(x0), 0.0
        for when, h, tau in calls:
            t_call = t + {"on time": 0.0, "late": 0.5, "early": -0.25}[when]
            messages.clear()
            if not (h > 0 and math.isfinite(h)):
                expected = "step size"
            elif when != "on time":
                expected = "currentCommunicationPoint"
            elif not math.isfinite(tau):
                expected = "tau"
            else:
                expected = None
            if expected is not None:
                with pytest.raises(PlantError, match=expected):
                    plant.do_step(t_call, h, tau)
                assert any(s == "error" and expected in m for s, m in messages), messages
                assert plant.outputs() == x
                continue
            x_new = advance(x, tau, model, h)
            accepted = plant.do_step(t_call, h, tau)
            if all(math.isfinite(v) for v in x_new):
                assert accepted
                assert_allclose(plant.outputs(), x_new, rtol=SAME_CODE_RTOL, atol=0)
                x, t = x_new, t + h
            else:
                assert not accepted
                assert any(s == "discard" and "non-finite" in m for s, m in messages)
                assert plant.outputs() == x


def test_step_before_initialization_is_refused(plant_fmu):
    """Call order: doStep right after instantiation, without initialization."""
    with FmuPlant(plant_fmu, log=lambda *a: None) as plant:
        with pytest.raises(PlantError, match="not initialized"):
            plant.do_step(0.0, 0.01, 0.0)
