"""pythonfmu slave of the damped Furuta pendulum (FMI 2.0 Co-Simulation).

The FMI 2.0 adapter of :mod:`furuta_fmi.fmi2`, made from the plant's variable
table, with the plant's model half (:mod:`furuta_fmus.FurutaPendulum.model`):
no physics and no variable list here.

The module has a project-unique name because pythonfmu loads it into its
host's ``sys.modules`` by that name.
"""

from __future__ import annotations

from furuta_fmi.fmi2 import TableSlave, offset_find_class_decref
from furuta_fmus.FurutaPendulum.model import PlantModel

# pythonfmu 0.7 takes a reference from this module's dict per instance: see
# furuta_fmi.fmi2.offset_find_class_decref (runs with each execution of this code).
offset_find_class_decref(globals())


class FurutaPendulum(PlantModel, TableSlave):
    """Damped Furuta pendulum with an internal 200 Hz classic RK4."""


__all__ = ["FurutaPendulum"]
