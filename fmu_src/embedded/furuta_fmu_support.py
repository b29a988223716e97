"""What the project's two pythonfmu (FMI 2.0) slaves share: variable registration.

Embedded in both FMI 2.0 FMUs; standard library and pythonfmu only.  The slaves'
classes still derive from ``Fmi2Slave`` directly, as pythonfmu's loader
expects, and call these helpers.  The refusal rules that do not depend on the
FMI version are in :mod:`furuta_fmu_common`.
"""

from __future__ import annotations

from pythonfmu import DefaultExperiment, Real

#: The paper's run: 0 s to 10 s at the controller's 100 Hz.
DEFAULT_EXPERIMENT = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)



def register_real(slave, name: str, value, unit: str, description: str, **kwargs) -> None:
    """Set ``slave.<name> = value``, record its unit and register it as a Real.

    pythonfmu's Real has no unit: ``slave.units`` is what the build step
    writes into the modelDescription.
    """
    setattr(slave, name, value)
    slave.units[name] = unit
    slave.register_variable(Real(name, description=f"{description} [{unit}]", **kwargs))
