"""pythonfmu3 slave of the damped Furuta pendulum: FMI 3.0 Co-Simulation and Model Exchange.

The FMI 3.0 adapter of :mod:`furuta_fmi.fmi3`, made from the plant's variable
table (the same variables as the FMI 2.0 slave, plus ``time`` and the state
derivatives), with the plant's model half
(:mod:`furuta_fmus.FurutaPendulum.model`).  One class offers both interfaces:

* Co-Simulation: ``doStep`` integrates :func:`furuta_model.advance`, the
  classic RK4 with ceil(H / 5 ms) substeps, exactly as the FMI 2.0 slave;
* Model Exchange: the continuous states theta1 theta2 omega1 omega2 and their
  derivatives ``der(theta1)`` ... from :func:`furuta_model.dynamics`; no
  event indicators (the model has no events).

The module has a project-unique name because pythonfmu3 loads it into its
host's ``sys.modules`` by that name.
"""

from __future__ import annotations

from pythonfmu3 import Fmi3Slave

from furuta_fmi.fmi3 import TableSlave3
from furuta_fmus.FurutaPendulum.model import PlantModel


# Fmi3Slave is named among the bases (TableSlave3 derives from it already):
# pythonfmu3 0.3.4's builder finds the slave class by a regular expression on
# this file's text, the first class statement whose bases name Fmi3Slave.
class FurutaPendulum(PlantModel, TableSlave3, Fmi3Slave):
    """Damped Furuta pendulum, FMI 3.0: RK4 at 200 Hz in CS, its equations in ME."""


__all__ = ["FurutaPendulum"]
