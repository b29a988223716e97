"""What the project's two pythonfmu slaves share: variable registration, time checks.

Embedded in both FMUs; standard library and pythonfmu only.  The slaves'
classes still derive from ``Fmi2Slave`` directly, as pythonfmu's loader
expects, and call these helpers.
"""

from __future__ import annotations

from pythonfmu import DefaultExperiment, Real

AUTHOR = "Furuta SMC+ANN co-simulation project"
LICENSE = "MIT"
#: The paper's run: 0 s to 10 s at the controller's 100 Hz.
DEFAULT_EXPERIMENT = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

# currentCommunicationPoint must equal the FMU's own time; masters that compute
# t_k = t0 + k h differ from t_{k-1} + h by a few ulp, far below this relative
# tolerance, while a skipped or repeated step is off by a whole step.
TIME_RELATIVE_TOLERANCE = 1e-9


def register_real(slave, name: str, value, unit: str, description: str, **kwargs) -> None:
    """Set ``slave.<name> = value``, record its unit and register it as a Real.

    pythonfmu's Real has no unit: ``slave.units`` is what the build step
    writes into the modelDescription.
    """
    setattr(slave, name, value)
    slave.units[name] = unit
    slave.register_variable(Real(name, description=f"{description} [{unit}]", **kwargs))


def time_problem(current_time: float, own_time: float) -> str:
    """Why ``currentCommunicationPoint`` is refused ("" if it equals the FMU's time)."""
    if abs(current_time - own_time) <= TIME_RELATIVE_TOLERANCE * max(1.0, abs(own_time)):
        return ""
    return (f"currentCommunicationPoint {current_time!r} s is not the FMU's time "
            f"{own_time!r} s (steps must be contiguous)")
