"""The closed loop as a system of FMUs: components, connections, parameter values, experiment.

:func:`closed_loop_system` describes the plant FMU and the controller FMU,
their five connections (the plant's states to the controller's inputs of the
same names, the controller's torque to the plant's input), the parameter
values of a :class:`cosim.config.Scenario` and the experiment.  The system
files (:mod:`cosim.system.ssd`, :mod:`cosim.system.osp`) and the master
(:mod:`cosim.system.simulation`) all start from such a description.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from cosim.config import Scenario
from cosim.fmu import model_description
from cosim.registry import is_smc
from cosim.variables import (
    CONTROLLER,
    PLANT,
    PLANT_OUTPUTS,
    TORQUE,
    controller_parameter_values,
    plant_start_values,
)

SYSTEM_NAME = "FurutaClosedLoop"
PLANT_FMU = f"{PLANT.model_identifier}.fmu"
CONTROLLER_FMU = f"{CONTROLLER.model_identifier}.fmu"


class SystemFileError(ValueError):
    """A system file is invalid or does not describe a runnable system."""


@dataclass(frozen=True)
class Component:
    """One FMU instance of the system."""

    name: str
    fmu: str  #: file name of the FMU
    parameters: dict  #: start values of parameters, by variable name


@dataclass(frozen=True)
class Connection:
    """Output ``start`` = (component, variable) feeds input ``end``."""

    start: tuple
    end: tuple


@dataclass(frozen=True)
class SystemDescription:
    """Components, connections and experiment of a co-simulation."""

    name: str
    components: tuple
    connections: tuple
    start_time: float
    stop_time: float
    step: float

    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        raise SystemFileError(f"system {self.name} has no component {name!r}")


def _finite_values(values: dict, table=PLANT) -> dict:
    """``values`` without the non-finite ones, which are left to the FMU's start value.

    The parameters that may be non-finite are the torque limit, tau_max of the plant
    and tau_max_hat of the controller's model, whose default inf (no limit) is the
    FMU's start; libcosim reads neither ``inf`` nor XML Schema's ``INF`` in a system
    file, so the files leave it out and the FMU keeps its start.  A non-finite value
    other than a parameter's start cannot be said so.

    Raises
    ------
    SystemFileError
        For a non-finite value that is not the start value of ``table`` (the
        variable table of the FMU).
    """
    starts = table.start_values()
    out = {}
    for name, value in values.items():
        if math.isfinite(value):
            out[name] = value
        elif starts.get(name) != value:
            raise SystemFileError(
                f"a system file cannot set {name} = {value!r}: only its "
                f"start value may be non-finite"
            )
    return out


def closed_loop_system(scenario: Scenario) -> SystemDescription:
    """The plant + controller system of ``scenario`` (its parameters, 0 to t_end).

    Raises
    ------
    SystemFileError
        If the scenario's controller is not an SMC variant: the controller FMU
        implements those only.
    """
    if not is_smc(scenario.controller):
        raise SystemFileError(
            f"the controller FMU implements the SMC variants only, not {scenario.controller}"
        )
    plant = Component(
        "plant",
        PLANT_FMU,
        _finite_values(plant_start_values(scenario.plant, scenario.initial_state)),
    )
    controller = Component(
        "controller",
        CONTROLLER_FMU,
        _finite_values(
            controller_parameter_values(
                scenario.controller,
                scenario.params,
                scenario.theta1_ref,
                scenario.step,
                scenario.controller_model(),
            ),
            CONTROLLER,
        ),
    )
    inputs = set(CONTROLLER.inputs)
    connections = (
        *(Connection(("plant", n), ("controller", n)) for n in PLANT_OUTPUTS if n in inputs),
        Connection(("controller", TORQUE), ("plant", TORQUE)),
    )
    return SystemDescription(
        SYSTEM_NAME, (plant, controller), connections, 0.0, scenario.t_end, scenario.step
    )


def fmu_variables(fmu: Path) -> dict:
    """name -> (causality, type, unit) of every variable of an FMU, from its modelDescription."""
    return {v.name: (v.causality, v.type, v.unit) for v in model_description(fmu).modelVariables}


def unit_definitions(fmu: Path) -> dict:
    """Unit name -> its nonzero SI base-unit exponents (text), as the FMU defines them."""
    units = {}
    for unit in model_description(fmu).unitDefinitions:
        base = unit.baseUnit
        units[unit.name] = {
            k: str(getattr(base, k))
            for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
            if base is not None and getattr(base, k)
        }
    return units


__all__ = [
    "CONTROLLER_FMU",
    "Component",
    "Connection",
    "PLANT_FMU",
    "SYSTEM_NAME",
    "SystemDescription",
    "SystemFileError",
    "closed_loop_system",
    "fmu_variables",
    "unit_definitions",
]
