"""Each model folder's variable table (``furuta_fmus.<Model>.variables``), built anew,
against its FMUs.

A table is built once, when its module is imported; a test that only reads
``TABLE`` never runs the code that builds it again.  Here every model folder's
``_variables()`` runs in the test, and the table it gives is checked against
the modelDescription of every built FMU of the model (each edition the build
makes, FMI 2.0 and 3.0, pythonfmu and native, with the interfaces each
offers): every variable's name, value reference, causality, variability,
initial, description with its unit, type, start value and derivative; in FMI
2.0 also the dependencies of the outputs, the derivatives and the initial
unknowns.

What this checks: ``make test`` builds the FMUs from the same tables, so it
shows that the build writes what the table says (a stale or hand-edited build
fails it).  Under ``make mutate`` the FMUs, built before, keep the unmutated
table while ``_variables()`` here runs a mutant: there the FMU is the
oracle of the unmutated table.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import zipfile
from xml.etree import ElementTree

import furuta_fmus
import pytest
from furuta_fmi.variables import CO_SIMULATION, MODEL_EXCHANGE

from cosim.data import PROJECT_BUILD

#: Every model folder (a package of furuta_fmus with a variables module).
MODELS = sorted(m.name for m in pkgutil.iter_modules(furuta_fmus.__path__) if m.ispkg)
#: Every built FMU of a model folder (each edition the build makes; the copies in the
#: system folders left out), as a path relative to build/.
BUILT = sorted(
    str(p.relative_to(PROJECT_BUILD))
    for m in MODELS
    for p in PROJECT_BUILD.glob(f"**/{m}.fmu")
    if not any(
        part.startswith(("mutation", "cross-check")) or part.endswith("ClosedLoop")
        for part in p.relative_to(PROJECT_BUILD).parts[:-1]
    )
)


def _fresh_table(model: str):
    module = importlib.import_module(f"furuta_fmus.{model}.variables")
    return dataclasses.replace(module.TABLE, variables=tuple(module._variables()))


def _model_description(path):
    with zipfile.ZipFile(path) as z:
        return ElementTree.fromstring(z.read("modelDescription.xml"))


def test_there_are_model_folders_and_their_fmus():
    assert {"FurutaPendulum", "SmcAnnController"} <= set(MODELS)
    assert {"FurutaPendulum.fmu", "SmcAnnController.fmu"} <= set(BUILT), (
        f"the FMUs are not built in {PROJECT_BUILD}: run 'make fmu'"
    )


def _fmi_version(path) -> int:
    return int(_model_description(path).get("fmiVersion")[0])


@pytest.mark.parametrize("fmu", [f for f in BUILT if _fmi_version(PROJECT_BUILD / f) == 2])
def test_the_table_built_anew_is_what_the_fmi2_fmus_declare(fmu):
    path = PROJECT_BUILD / fmu
    model = path.stem
    root = _model_description(path)
    interfaces = tuple(
        i
        for i, tag in ((CO_SIMULATION, "CoSimulation"), (MODEL_EXCHANGE, "ModelExchange"))
        if root.find(tag) is not None
    )
    table = _fresh_table(model)
    expected = table.edition(2, interfaces)
    declared = root.find("ModelVariables").findall("ScalarVariable")
    assert [v.get("name") for v in declared] == [v.name for v in expected]
    index = {v.name: i + 1 for i, v in enumerate(expected)}  # FMI 2.0 indices are 1-based
    references = table.value_references(2)
    for var, element in zip(expected, declared):
        typed = next(iter(element))
        assert int(element.get("valueReference")) == references[var.name], var.name
        assert element.get("causality") == var.causality, var.name
        assert element.get("variability") == var.variability, var.name
        assert element.get("initial") == var.initial, var.name
        assert element.get("description") == var.documented_description, var.name
        assert typed.tag == var.type, var.name
        assert (typed.get("unit") or "") == var.unit, var.name
        if var.start is None:
            assert typed.get("start") is None, var.name
        else:
            assert type(var.start)(typed.get("start")) == var.start, var.name
        derivative = typed.get("derivative")
        assert derivative == (
            None if var.derivative_of is None else str(index[var.derivative_of])
        ), var.name
    names = {i: n for n, i in index.items()}
    declared_deps = {}
    for section in ("Outputs", "Derivatives"):
        for unknown in root.find("ModelStructure").findall(f"{section}/Unknown"):
            deps = (unknown.get("dependencies") or "").split()
            declared_deps[names[int(unknown.get("index"))]] = [names[int(d)] for d in deps]
    assert declared_deps == table.direct_dependencies(2, interfaces)
    initial = {
        names[int(u.get("index"))]: [names[int(d)] for d in u.get("dependencies").split()]
        for u in root.find("ModelStructure").findall("InitialUnknowns/Unknown")
        if u.get("dependencies")
    }
    assert initial == table.initial_dependencies()


@pytest.mark.parametrize("fmu", [f for f in BUILT if _fmi_version(PROJECT_BUILD / f) == 3])
def test_the_table_built_anew_is_what_the_fmi3_fmus_declare(fmu):
    """The FMI 3.0 editions: their variables, ``time`` first."""
    path = PROJECT_BUILD / fmu
    model = path.stem
    root = _model_description(path)
    interfaces = tuple(
        i
        for i, tag in ((CO_SIMULATION, "CoSimulation"), (MODEL_EXCHANGE, "ModelExchange"))
        if root.find(tag) is not None
    )
    table = _fresh_table(model)
    expected = table.edition(3, interfaces)
    declared = list(root.find("ModelVariables"))
    assert [v.get("name") for v in declared] == [v.name for v in expected]
    references = table.value_references(3)
    for var, element in zip(expected, declared):
        assert element.tag == var.fmi3_type, var.name
        assert int(element.get("valueReference")) == references[var.name], var.name
        assert (element.get("causality"), element.get("variability"), element.get("initial")) == (
            var.causality,
            var.variability,
            var.initial,
        ), var.name
        assert element.get("description") == var.documented_description, var.name
        assert (element.get("unit") or "") == var.unit, var.name
        if var.start is None:
            assert element.get("start") is None, var.name
        else:
            assert type(var.start)(element.get("start")) == var.start, var.name
        derivative = element.get("derivative")
        assert derivative == (
            None if var.derivative_of is None else str(references[var.derivative_of])
        ), var.name


def test_a_co_simulation_edition_has_the_co_simulation_description():
    """The plant's description names Model Exchange only in an edition that offers it."""
    from furuta_fmi.variables import CO_SIMULATION, MODEL_EXCHANGE
    from furuta_fmus.FurutaPendulum import TABLE

    assert TABLE.description_with_model_exchange
    assert TABLE.description_for((CO_SIMULATION,)) == TABLE.description
    assert TABLE.description_for((CO_SIMULATION, MODEL_EXCHANGE)) == (
        TABLE.description_with_model_exchange
    )
    assert TABLE.description != TABLE.description_with_model_exchange


@pytest.mark.parametrize("model", MODELS)
def test_the_table_built_anew_is_the_one_the_module_built(model):
    """Every field of every variable, also those no modelDescription shows (computed_by,
    initializes, the interfaces): the table built at import is the oracle of
    ``_variables()`` run again."""
    module = importlib.import_module(f"furuta_fmus.{model}.variables")
    assert _fresh_table(model).variables == module.TABLE.variables


def test_the_names_by_default_are_those_of_the_fmi2_co_simulation_edition():
    from furuta_fmus.FurutaPendulum import TABLE

    md = _model_description(PROJECT_BUILD / "FurutaPendulum.fmu")
    names = [v.get("name") for v in md.iter("ScalarVariable")]
    assert list(TABLE.names()) == names
    assert list(TABLE.names("input")) == [
        v.get("name") for v in md.iter("ScalarVariable") if v.get("causality") == "input"
    ]
