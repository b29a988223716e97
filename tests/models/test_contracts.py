"""Small contracts of the model's and the controller's public functions: bad names and codes.

README: bad input gets a clear error naming the problem.
"""

from __future__ import annotations

import pytest
from furuta_model import ParameterError, parameter_info

from controllers import ControllerError, Variant, gain_info


def test_unknown_gain_and_parameter_are_named():
    with pytest.raises(ControllerError, match="unknown gain 'kappa'"):
        gain_info("kappa")
    with pytest.raises(ParameterError, match="unknown plant parameter 'm1'"):
        parameter_info("m1")


@pytest.mark.parametrize("code", [True, False, 1.0, "1", 3, -1, None])
def test_variant_codes_are_the_integers_0_1_2_only(code):
    with pytest.raises(
        ControllerError, match="variant must be 0 \\(smc-sgn\\), 1 \\(smc-sat\\), 2 \\(smc-ann\\)"
    ):
        Variant.from_code(code)


def test_variant_codes_round_trip():
    assert [Variant.from_code(v.code) for v in Variant] == list(Variant)
    assert [v.code for v in Variant] == [0, 1, 2]


def test_model_estimate_takes_per_parameter_errors_and_names_bad_ones():
    from furuta_model import PendulumParameters

    p = PendulumParameters()
    m = p.model_estimate(0.1, m2=-0.2, I2=0.5)
    assert (m.m2, m.l1, m.l2, m.I1, m.I2) == (
        p.m2 * 0.8,
        p.l1 * 1.1,
        p.l2 * 1.1,
        p.I1 * 1.1,
        p.I2 * 1.5,
    )
    assert (m.c1, m.c2, m.g) == (0.0, 0.0, p.g)
    with pytest.raises(
        ParameterError, match="no model error for 'g'; uncertain parameters: m2, l1, l2, I1, I2"
    ):
        p.model_estimate(0.1, g=0.1)
    for bad in (-1.0, -1.5, float("nan"), True, "0.1"):
        with pytest.raises(
            ParameterError, match=f"model error of l1 must be finite and > -1, got {bad!r}"
        ):
            p.model_estimate(0.1, l1=bad)
    assert p.model_estimate(-0.999).m2 == pytest.approx(p.m2 * 0.001)


def test_gain_and_parameter_info_give_the_defaults():
    from furuta_model import PendulumParameters

    from controllers import ControllerGains

    assert gain_info("alpha_u")["default"] == ControllerGains().alpha_u
    assert parameter_info("m2")["default"] == PendulumParameters().m2


def test_a_parameter_field_of_an_unknown_range_is_refused_naming_the_known_ones():
    from furuta_model.parameters import RANGES, _param

    with pytest.raises(
        ValueError, match=f"unknown parameter range 'sideways'; known: {', '.join(RANGES)}$"
    ):
        _param(1.0, "kg", "m", "a mass", valid="sideways")


def test_the_controller_model_names_an_unknown_parameter_and_its_own():
    from furuta_model import ParameterError, controller_model, model_parameter_names

    with pytest.raises(ParameterError) as info:
        controller_model(m2=0.5, zz=1.0, aa=2.0)
    assert str(info.value) == (
        "'aa' is not a parameter of the controller's model; its parameters: "
        + ", ".join(model_parameter_names())
    )
