"""The controller protocol's parameter handling (``controllers.protocol``), called directly.

What the protocol's docstring promises: ``parameter_table`` reads name,
default, unit and description from a ``Parameters`` dataclass (empty when the
class declares none; a TypeError for one that is not a dataclass or lacks a
default); ``make_parameters`` converts ``NAME=VALUE`` text to the type of
each default (bool from 1/true/yes and 0/false/no, whole numbers for int,
finite numbers for float, anything else as given), refuses an unknown name
listing the known ones, and turns the dataclass's own refusal into a
ValueError naming the class.  The command line's replay of these
(tests/controllers/test_plugins.py) runs in a subprocess; these run the functions here.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from controllers import Column, ParameterInfo, make_parameters, parameter_table


class WithParameters:
    @dataclasses.dataclass(frozen=True)
    class Parameters:
        gain: float = dataclasses.field(
            default=1.5, metadata={"unit": "N.m/rad", "description": "a gain"}
        )
        count: int = 3
        on: bool = False
        mode: str = "fast"

        def __post_init__(self):
            if self.gain < 0:
                raise ValueError("gain must be >= 0")


class WithoutParameters:
    pass


class NotADataclass:
    class Parameters:
        gain = 1.0


class NoDefault:
    @dataclasses.dataclass
    class Parameters:
        gain: float


def test_the_table_reads_names_defaults_units_and_descriptions():
    table = parameter_table(WithParameters)
    assert table == (
        ParameterInfo("gain", 1.5, "N.m/rad", "a gain"),
        ParameterInfo("count", 3, "", ""),
        ParameterInfo("on", False, "", ""),
        ParameterInfo("mode", "fast", "", ""),
    )
    assert all(isinstance(p, ParameterInfo) for p in table)
    assert parameter_table(WithoutParameters) == ()


def test_the_table_refuses_what_is_no_parameter_dataclass():
    with pytest.raises(TypeError, match=r"^NotADataclass\.Parameters must be a dataclass$"):
        parameter_table(NotADataclass)
    with pytest.raises(TypeError, match=r"^NoDefault\.Parameters\.gain has no default$"):
        parameter_table(NoDefault)

    # An instance of a dataclass is not a class: refused too.
    class Instance:
        Parameters = WithParameters.Parameters()

    with pytest.raises(TypeError, match="must be a dataclass"):
        parameter_table(Instance)


@pytest.mark.parametrize(
    "text,value",
    [
        ("1", True),
        ("true", True),
        (" Yes ", True),
        ("TRUE", True),
        ("0", False),
        ("false", False),
        ("no", False),
        (" NO", False),
        (1, True),
        (0, False),
        (True, True),
    ],
)
def test_booleans_from_text_or_numbers(text, value):
    params = make_parameters(WithParameters, {"on": text})
    assert params.on is value


@pytest.mark.parametrize("text", ["2", "y", "on", ""])
def test_a_boolean_of_another_spelling_is_refused(text):
    with pytest.raises(ValueError, match=rf"^on: {text!r} is not a boolean$"):
        make_parameters(WithParameters, {"on": text})


@pytest.mark.parametrize(
    "text,value", [("4", 4), ("4.0", 4), (" -2 ", -2), (7.0, 7), ("1e3", 1000)]
)
def test_whole_numbers(text, value):
    params = make_parameters(WithParameters, {"count": text})
    assert params.count == value and type(params.count) is int


@pytest.mark.parametrize("text", ["4.5", "four", None, "inf", "nan"])
def test_a_whole_number_that_is_not_one_is_refused(text):
    with pytest.raises(ValueError, match=rf"^count: {text!r} is not a whole number$"):
        make_parameters(WithParameters, {"count": text})


@pytest.mark.parametrize("text,value", [("2.25", 2.25), (" 3 ", 3.0), (0, 0.0), ("1e-3", 1e-3)])
def test_real_numbers(text, value):
    params = make_parameters(WithParameters, {"gain": text})
    assert params.gain == value and type(params.gain) is float


@pytest.mark.parametrize(
    "text,why",
    [
        ("x", "is not a number"),
        (None, "is not a number"),
        ("nan", "is not a finite number"),
        ("-inf", "is not a finite number"),
        (math.inf, "is not a finite number"),
    ],
)
def test_a_real_number_that_is_not_one_is_refused(text, why):
    with pytest.raises(ValueError, match=rf"^gain: {text!r} {why}$"):
        make_parameters(WithParameters, {"gain": text})


def test_other_kinds_are_passed_as_given_and_defaults_kept():
    params = make_parameters(WithParameters, {"mode": " slow"})
    assert params == WithParameters.Parameters(mode=" slow")
    assert make_parameters(WithParameters, {}) == WithParameters.Parameters()


def test_an_unknown_name_is_refused_with_the_known_ones():
    with pytest.raises(
        ValueError,
        match=r"^unknown parameter 'gian' of WithParameters; "
        r"known: gain, count, on, mode$",
    ):
        make_parameters(WithParameters, {"gain": "1", "gian": "2"})
    with pytest.raises(
        ValueError,
        match=r"^unknown parameter 'k' of WithoutParameters; "
        r"known: none$",
    ):
        make_parameters(WithoutParameters, {"k": "1"})
    assert make_parameters(WithoutParameters, {}) is None


def test_the_dataclass_refusal_is_a_value_error_as_it_is():
    with pytest.raises(ValueError, match=r"^gain must be >= 0$"):
        make_parameters(WithParameters, {"gain": "-1"})


def test_a_type_error_of_the_dataclass_names_the_class():
    class Strict:
        @dataclasses.dataclass(frozen=True)
        class Parameters:
            gain: float = 1.0

            def __post_init__(self):
                raise TypeError("gain: wrong kind")

    with pytest.raises(ValueError, match=r"^Strict: gain: wrong kind$"):
        make_parameters(Strict, {"gain": "2"})


@pytest.mark.parametrize(
    "columns, message",
    [
        ([], "columns must be a tuple of controllers.Column"),
        (("s",), "columns must be a tuple of controllers.Column"),
        ((Column("tau", "N.m", "x"),), "columns must have distinct names other than tau"),
        (
            (Column("s", "rad", "x"), Column("s", "rad", "y")),
            "columns must have distinct names other than tau",
        ),
    ],
)
def test_logged_columns_refuses_each_bad_declaration_by_its_rule(columns, message):
    from controllers.protocol import logged_columns

    bad = type("Bad", (), {"columns": columns})
    with pytest.raises(TypeError) as info:
        logged_columns(bad)
    assert str(info.value) == f"Bad.{message}"
    good = (Column("s", "rad", "x"), Column("e", "J", "y"))
    assert logged_columns(type("Good", (), {"columns": good})) == good
