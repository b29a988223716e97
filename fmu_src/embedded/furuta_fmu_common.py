"""What the plant's slaves share whatever their FMI version: the refusal rules.

Embedded in the FMUs; standard library and :mod:`furuta_model` only (no
pythonfmu of either version), so the FMI 2.0 and the FMI 3.0 slave can both
import it.  Each function answers *why* a call cannot be taken as a message
("" when it can): the slaves turn a message into a log entry at status error,
never into an exception (neither pythonfmu survives one; see the slaves).
"""

from __future__ import annotations

import math

from furuta_model import (MAX_SUBSTEP, ParameterError, PendulumParameters, PendulumState,
                          check_state, parameter_names)

AUTHOR = "Furuta SMC+ANN co-simulation project"
LICENSE = "MIT"

# currentCommunicationPoint must equal the FMU's own time; masters that compute
# t_k = t0 + k h differ from t_{k-1} + h by a few ulp, far below this relative
# tolerance, while a skipped or repeated step is off by a whole step.
TIME_RELATIVE_TOLERANCE = 1e-9

# One doStep integrates ceil(H / 5 ms) substeps; a step needing more than this
# (H > 5000 s) is refused, so that one call cannot run for hours (H = 1e300
# would never return).
MAX_SUBSTEPS_PER_STEP = 1_000_000

#: Why an instance refuses before a successful initialization.
NOT_INITIALIZED = "not initialized"


def time_problem(current_time: float, own_time: float) -> str:
    """Why ``currentCommunicationPoint`` is refused ("" if it equals the FMU's time)."""
    if abs(current_time - own_time) <= TIME_RELATIVE_TOLERANCE * max(1.0, abs(own_time)):
        return ""
    return (f"currentCommunicationPoint {current_time!r} s is not the FMU's time "
            f"{own_time!r} s (steps must be contiguous)")


def step_problem(current_time: float, step_size: float, own_time: float, tau: float) -> str:
    """Why ``doStep(current_time, step_size)`` with input ``tau`` cannot be taken ("" if it can)."""
    if not (step_size > 0.0 and math.isfinite(step_size)):
        return f"communication step size must be finite and > 0, got {step_size!r}"
    if step_size > MAX_SUBSTEPS_PER_STEP * MAX_SUBSTEP:
        return (f"communication step size {step_size!r} s needs more than "
                f"{MAX_SUBSTEPS_PER_STEP} internal steps of {MAX_SUBSTEP} s")
    problem = time_problem(current_time, own_time)
    if problem:
        return problem
    if not math.isfinite(tau):
        return f"input tau must be finite, got {tau!r}"
    return ""


def read_setup(values) -> tuple[PendulumParameters, PendulumState]:
    """Parameters and initial state from ``values(name)``, the slave's current values.

    Raises
    ------
    furuta_model.ParameterError
        Naming the first parameter or initial-state value out of range.
    """
    params = PendulumParameters(**{n: values(n) for n in parameter_names()})
    x0 = check_state(PendulumState(*(values(f"{n}_0") for n in PendulumState._fields)))
    return params, x0


__all__ = ["AUTHOR", "LICENSE", "MAX_SUBSTEPS_PER_STEP", "NOT_INITIALIZED", "ParameterError",
           "TIME_RELATIVE_TOLERANCE", "read_setup", "step_problem", "time_problem"]
