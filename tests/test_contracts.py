"""Small contracts of the model's and the controller's public functions: bad names and codes.

README: bad input gets a clear error naming the problem.
"""

from __future__ import annotations

import pytest

from controllers import ControllerError, Variant, gain_info
from furuta_model import ParameterError, parameter_info


def test_unknown_gain_and_parameter_are_named():
    with pytest.raises(ControllerError, match="unknown gain 'kappa'"):
        gain_info("kappa")
    with pytest.raises(ParameterError, match="unknown plant parameter 'm1'"):
        parameter_info("m1")


@pytest.mark.parametrize("code", [True, False, 1.0, "1", 3, -1, None])
def test_variant_codes_are_the_integers_0_1_2_only(code):
    with pytest.raises(ControllerError, match="variant must be 0 \\(smc-sgn\\), 1 \\(smc-sat\\), "
                                             "2 \\(smc-ann\\)"):
        Variant.from_code(code)


def test_variant_codes_round_trip():
    assert [Variant.from_code(v.code) for v in Variant] == list(Variant)
    assert [v.code for v in Variant] == [0, 1, 2]
