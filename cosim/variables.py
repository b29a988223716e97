"""The FMUs' variables as the master uses them, read from the models' variable tables.

The one module of :mod:`cosim` that reads the tables of ``fmu_src/embedded/furuta_fmus/``
(``furuta_fmus``): the master's port lists, the scenario's initial-state
settings and the CLI's state flags come from here, so that a variable added
to or renamed in a table changes them all.
"""

from __future__ import annotations

from furuta_fmus.FurutaPendulum import TABLE as PLANT
from furuta_fmus.FurutaPendulum import start_values as plant_start_values
from furuta_fmus.SmcAnnController import TABLE as CONTROLLER
from furuta_fmus.SmcAnnController import parameter_values as controller_parameter_values
from furuta_model import PendulumState

#: The plant outputs a run logs, in state order: the states (those with an initial value).
PLANT_OUTPUTS = tuple(PLANT.initial_values)
#: The plant's input, and the controller's output, that closes the loop.
(TORQUE,) = PLANT.inputs
#: The plant FMU's initial-value parameter of each state, in state order (``theta1_0`` ...).
INITIAL_STATE_NAMES = tuple(PLANT.initial_values[n] for n in PendulumState._fields)
#: Variables a plant FMU must have, whatever its FMI version and interface.
REQUIRED_PLANT_NAMES = PLANT.names()


def initial_state_units() -> dict[str, str]:
    """Unit of each initial-state parameter, by name (the CLI's state flags)."""
    return {name: PLANT[name].unit for name in INITIAL_STATE_NAMES}


__all__ = [
    "CONTROLLER",
    "INITIAL_STATE_NAMES",
    "PLANT",
    "PLANT_OUTPUTS",
    "REQUIRED_PLANT_NAMES",
    "TORQUE",
    "controller_parameter_values",
    "initial_state_units",
    "plant_start_values",
]
