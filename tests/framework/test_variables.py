"""The variable table's own rules (``furuta_fmi.variables``): a bad table is an error naming it.

The models' tables are built when their modules are imported, so their checks
run only there; here each rule of :class:`Variable` and :class:`VariableTable`
is broken once on a small table written in the test, and the error must name
the variable and what is wrong, as the docstrings state; a good table answers
its look-ups (by name, membership, iteration, value references, the
dependencies per edition) as written out here.
"""

from __future__ import annotations

import pytest
from furuta_fmi.variables import (
    CO_SIMULATION,
    INTERFACES,
    MODEL_EXCHANGE,
    TableError,
    Variable,
    VariableTable,
)


def _table(*variables):
    return VariableTable("Toy", "a toy model", tuple(variables), (0.0, 1.0, 0.1))


def _good():
    return _table(
        Variable("time", "independent", "continuous", "time", unit="s", fmi_versions=(3,)),
        Variable("k", "parameter", "fixed", "gain", unit="1", start=2.0),
        Variable("x_0", "parameter", "fixed", "initial x", unit="m", start=0.5, initializes="x"),
        Variable("u", "input", "continuous", "force", unit="N", start=0.0),
        Variable(
            "x",
            "output",
            "continuous",
            "position",
            unit="m",
            initial="calculated",
            depends_on=("x",),
        ),
        Variable(
            "y", "output", "continuous", "k u", unit="N", initial="calculated", depends_on=("u",)
        ),
        Variable(
            "der(x)",
            "local",
            "continuous",
            "rate of x",
            unit="m/s",
            depends_on=("x", "u"),
            derivative_of="x",
            interfaces=(MODEL_EXCHANGE,),
        ),
    )


@pytest.mark.parametrize(
    "field,value,needle",
    [
        ("causality", "outward", "variable 'v': causality 'outward' is not one of"),
        ("variability", "sometimes", "variable 'v': variability 'sometimes' is not one of"),
        ("initial", "guessed", "variable 'v': initial 'guessed' is not one of"),
        ("type", "Float32", "variable 'v': type 'Float32' is not one of"),
        ("interfaces", (), "variable 'v': interfaces ()"),
        ("interfaces", ("co-simulation", "scheduled"), "variable 'v': interfaces"),
    ],
)
def test_a_bad_field_of_a_variable_is_an_error_naming_it(field, value, needle):
    fields = dict(name="v", causality="output", variability="continuous", description="d")
    fields[field] = value
    with pytest.raises(TableError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        Variable(**fields)


def test_a_good_variable_is_made():
    for causality in ("parameter", "input", "output", "local", "independent"):
        assert Variable("v", causality, "continuous", "d").causality == causality
    v = Variable(
        "v",
        "output",
        "continuous",
        "d",
        unit="m",
        type="Integer",
        initial="exact",
        interfaces=(CO_SIMULATION,),
    )
    assert (v.documented_description, v.fmi3_type) == ("d [m]", "Int32")
    assert Variable("w", "local", "continuous", "plain").documented_description == "plain"


def test_a_name_listed_twice_is_an_error():
    with pytest.raises(TableError, match="Toy: variable 'a' is listed twice"):
        _table(
            Variable("a", "input", "continuous", "1"),
            Variable("b", "input", "continuous", "2"),
            Variable("a", "output", "continuous", "3"),
        )


@pytest.mark.parametrize("reference", ["depends_on", "initializes", "derivative_of"])
def test_a_reference_to_an_unknown_variable_is_an_error(reference):
    value = ("ghost",) if reference == "depends_on" else "ghost"
    with pytest.raises(TableError, match="Toy: 'x' names the unknown variable 'ghost'"):
        _table(
            Variable("u", "input", "continuous", "u"),
            Variable("x", "output", "continuous", "x", **{reference: value}),
        )


def test_a_variable_of_every_interface_after_a_restricted_one_is_an_error():
    with pytest.raises(TableError, match="Toy: 'y' follows a variable of fewer interfaces"):
        _table(
            Variable("x", "output", "continuous", "x", interfaces=(MODEL_EXCHANGE,)),
            Variable("y", "output", "continuous", "y"),
        )


def test_a_good_table_answers_its_look_ups():
    table = _good()
    assert table["k"].start == 2.0 and "k" in table and "ghost" not in table
    with pytest.raises(KeyError, match="Toy has no variable 'ghost'"):
        table["ghost"]
    assert [v.name for v in table] == ["time", "k", "x_0", "u", "x", "y", "der(x)"]
    assert table.value_references(2) == {"k": 0, "x_0": 1, "u": 2, "x": 3, "y": 4, "der(x)": 5}
    assert table.value_references(3) == {
        "time": 0,
        "k": 1,
        "x_0": 2,
        "u": 3,
        "x": 4,
        "y": 5,
        "der(x)": 6,
    }
    assert table.initial_values == {"x": "x_0"}
    assert table.start_values() == {"k": 2.0, "x_0": 0.5, "u": 0.0}
    assert table.derivatives == {"x": "der(x)"}
    assert table.initial_dependencies() == {"x": ["x_0"]}


def test_the_dependencies_follow_the_edition():
    """FMI 2.0 Co-Simulation declares dependencies on inputs only; with Model Exchange
    and in FMI 3.0 on inputs and states, the derivatives' included."""
    table = _good()
    assert table.direct_dependencies(2, (CO_SIMULATION,)) == {"x": [], "y": ["u"]}
    assert table.direct_dependencies(2, INTERFACES) == {
        "x": ["x"],
        "y": ["u"],
        "der(x)": ["x", "u"],
    }
    assert table.direct_dependencies(3, (CO_SIMULATION,)) == {"x": ["x"], "y": ["u"]}
    undeclared = _table(Variable("x", "output", "continuous", "x"))
    with pytest.raises(TableError, match="Toy: 'x' declares no dependencies"):
        undeclared.direct_dependencies(2, (CO_SIMULATION,))


def test_a_variable_outside_the_vocabulary_names_what_is_allowed():
    from furuta_fmi.variables import Variable

    with pytest.raises(TableError) as info:
        Variable("x", causality="bogus", variability="fixed", description="x")
    assert str(info.value) == (
        "variable 'x': causality 'bogus' is not one of "
        "'parameter', 'input', 'output', 'local', 'independent'"
    )
