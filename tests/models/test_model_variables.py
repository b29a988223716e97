"""Each model folder's variable table (``furuta_fmus.<Model>.variables``), built anew, against its FMUs.

A table is built once, when its module is imported; a test that only reads
``TABLE`` never runs the code that builds it again.  Here every model folder's
``_variables()`` runs in the test, and the table it gives is checked against
the modelDescription of the model's built FMUs, written by the build: the
FMI 2.0 pythonfmu edition (Co-Simulation) and the native FMI 2.0 edition
(Co-Simulation and Model Exchange, with the state derivatives): every
variable's name, value reference, causality, variability, initial, description
with its unit, type, start value and derivative, and the dependencies of the
outputs and the derivatives.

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

import pytest

import furuta_fmus
from cosim.data import PROJECT_BUILD
from furuta_fmi.variables import CO_SIMULATION, MODEL_EXCHANGE

#: Every model folder (a package of furuta_fmus with a variables module).
MODELS = sorted(m.name for m in pkgutil.iter_modules(furuta_fmus.__path__) if m.ispkg)
EDITIONS = {"pythonfmu": "", "native": "native/"}


def _fresh_table(model: str):
    module = importlib.import_module(f"furuta_fmus.{model}.variables")
    return dataclasses.replace(module.TABLE, variables=tuple(module._variables()))


def _model_description(path):
    with zipfile.ZipFile(path) as z:
        return ElementTree.fromstring(z.read("modelDescription.xml"))


def test_there_are_model_folders():
    assert {"FurutaPendulum", "SmcAnnController"} <= set(MODELS)


@pytest.mark.parametrize("edition", sorted(EDITIONS))
@pytest.mark.parametrize("model", MODELS)
def test_the_table_built_anew_is_what_the_fmus_declare(model, edition):
    path = PROJECT_BUILD / f"{EDITIONS[edition]}{model}.fmu"
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu'")
    root = _model_description(path)
    interfaces = tuple(i for i, tag in ((CO_SIMULATION, "CoSimulation"),
                                        (MODEL_EXCHANGE, "ModelExchange"))
                       if root.find(tag) is not None)
    table = _fresh_table(model)
    expected = table.edition(2, interfaces)
    declared = root.find("ModelVariables").findall("ScalarVariable")
    assert [v.get("name") for v in declared] == [v.name for v in expected]
    index = {v.name: i + 1 for i, v in enumerate(expected)}   # FMI 2.0 indices are 1-based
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
        assert derivative == (None if var.derivative_of is None
                              else str(index[var.derivative_of])), var.name
    names = {i: n for n, i in index.items()}
    declared_deps = {}
    for section in ("Outputs", "Derivatives"):
        for unknown in root.find("ModelStructure").findall(f"{section}/Unknown"):
            deps = (unknown.get("dependencies") or "").split()
            declared_deps[names[int(unknown.get("index"))]] = [names[int(d)] for d in deps]
    assert declared_deps == table.direct_dependencies(2, interfaces)
