"""pythonfmu slave of the sliding mode controller (FMI 2.0 Co-Simulation).

The FMI 2.0 adapter of :mod:`furuta_fmi.fmi2`, made from the controller's
variable table, with the controller's model half
(:mod:`furuta_fmus.SmcAnnController.model`, which runs
:class:`controllers.SlidingModeController`, the code the Python master runs).

The module has a project-unique name because pythonfmu loads it into its
host's ``sys.modules`` by that name.
"""

from __future__ import annotations

from furuta_fmi.fmi2 import TableSlave, offset_find_class_decref
from furuta_fmus.SmcAnnController.model import ControllerModel

# pythonfmu 0.7 takes a reference from this module's dict per instance: see
# furuta_fmi.fmi2.offset_find_class_decref (runs with each execution of this code).
offset_find_class_decref(globals())


class SmcAnnController(ControllerModel, TableSlave):
    """Sliding mode controller of the Furuta pendulum, with optional RBF compensator."""


__all__ = ["SmcAnnController"]
