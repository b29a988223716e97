"""The model hooks' contract (:mod:`furuta_fmi.slave`): checked when a slave class is made.

A slave class is a model half combined with an adapter (``class Model(ModelHalf,
TableSlave)``).  A model that lacks a hook its adapter calls would otherwise raise
AttributeError inside pythonfmu at the first doStep (fmi2Fatal, and the double free
the adapters exist to avoid); the contract turns it into an error when the class is
made, that is when the build imports the slave.

Oracle: the hooks the adapters call, read from their source (every ``self.<hook>(``
in :mod:`furuta_fmi.slave`, :mod:`furuta_fmi.fmi2` and :mod:`furuta_fmi.fmi3` that
no framework class defines), so that a hook added to an adapter without adding it
to the contract fails here.
"""

from __future__ import annotations

import ast
import inspect

import pytest
from furuta_fmi import fmi2, fmi3, slave
from furuta_fmi.slave import CoSimulationHooks, HookError, ModelExchangeHooks, contract_hooks


class _AllHooks:
    """A model half that gives every hook (what each does does not matter here)."""

    def build_model(self):
        return ""

    def step_problem(self, current_time, step_size):
        return ""

    def advance_model(self, current_time, step_size):
        return ""

    def derivative_problem(self, before_initialization):
        return "", None

    def derivatives(self, params):
        return []


def _without(hook: str):
    """A model half like :class:`_AllHooks` that lacks ``hook``."""
    body = {n: v for n, v in vars(_AllHooks).items() if n != hook and not n.startswith("__")}
    return type(f"Without_{hook}", (), body)


ADAPTERS = [(fmi2.TableSlave, CoSimulationHooks), (fmi3.TableSlave3, ModelExchangeHooks)]


def test_the_contracts_name_the_hooks():
    assert contract_hooks(CoSimulationHooks) == ("build_model", "step_problem", "advance_model")
    assert contract_hooks(ModelExchangeHooks) == (
        "build_model",
        "step_problem",
        "advance_model",
        "derivative_problem",
        "derivatives",
    )


@pytest.mark.parametrize("adapter, contract", ADAPTERS, ids=["fmi2", "fmi3"])
def test_a_class_with_every_hook_is_made(adapter, contract):
    made = type("Complete", (_AllHooks, adapter), {})
    assert made.HOOKS is contract


@pytest.mark.parametrize("adapter, contract", ADAPTERS, ids=["fmi2", "fmi3"])
@pytest.mark.parametrize("hook", contract_hooks(ModelExchangeHooks))
def test_a_class_missing_a_hook_fails_when_it_is_made_naming_the_hook(adapter, contract, hook):
    half = _without(hook)
    if hook not in contract_hooks(contract):
        # FMI 2.0 offers Co-Simulation only: it never calls the derivatives
        type("CoSimulationOnly", (half, adapter), {})
        return
    with pytest.raises(
        HookError,
        match=rf"^Model: the model lacks the hook {hook} "
        rf"\(furuta_fmi\.slave\.{contract.__name__}\)$",
    ):
        type("Model", (half, adapter), {})


def test_a_class_missing_several_hooks_names_them_all():
    with pytest.raises(
        HookError,
        match="lacks the hooks build_model, step_problem, "
        "advance_model, derivative_problem, derivatives",
    ):
        type("Empty", (fmi3.TableSlave3,), {})


def test_the_contract_covers_every_hook_the_adapters_call():
    defined = set()
    for cls in (slave.SlaveCore, fmi2.TableSlave, fmi2.RefusingAccess, fmi3.TableSlave3):
        for klass in cls.__mro__:
            defined |= set(vars(klass))
    called = {}
    for module in (slave, fmi2, fmi3):
        for node in ast.walk(ast.parse(inspect.getsource(module))):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and isinstance(node.func.value, ast.Name)
                and node.func.value.id == "self"
                and node.func.attr not in defined
            ):
                called.setdefault(module.__name__, set()).add(node.func.attr)
    assert called.get("furuta_fmi.slave", set()) | called.get("furuta_fmi.fmi2", set()) <= set(
        contract_hooks(CoSimulationHooks)
    ), called
    assert set().union(*called.values()) == set(contract_hooks(ModelExchangeHooks)), called


def test_the_shipped_slaves_keep_the_contract():
    from furuta_fmus.FurutaPendulum.model import PlantModel
    from furuta_fmus.SmcAnnController.model import ControllerModel

    assert not slave.missing_hooks(PlantModel, ModelExchangeHooks)
    assert not slave.missing_hooks(ControllerModel, CoSimulationHooks)


def test_an_adapter_made_from_an_adapter_is_not_checked_the_classes_made_from_it_are():
    """A class that names its own HOOKS is an adapter (it calls the hooks, a model gives
    them): made without any hook; a model made from it lacking two names both."""
    adapter = type("MyAdapter", (fmi2.TableSlave,), {"HOOKS": CoSimulationHooks})
    assert adapter.HOOKS is CoSimulationHooks
    half = type("Half", (), {"build_model": _AllHooks.build_model})
    with pytest.raises(HookError) as info:
        type("Model", (half, adapter), {})
    assert "lacks the hooks step_problem, advance_model (" in str(info.value)
