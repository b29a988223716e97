"""The lifecycle of a slave, and the one step rule every model obeys.

A slave is in exactly one :class:`Lifecycle` state; why it refuses to step,
when it does, is a separate message (``Slave.refusal``), so that the state
can be compared without parsing text:

=======================  ===================================================
state                    FMI 2.0 / 3.0 state it stands for
=======================  ===================================================
``INSTANTIATED``         instantiated, and initialization mode: parameters
                         and initial values may be set, no step is taken
``STEPPING``             slaveInitialized / Step Mode: doStep advances time
``REFUSED``              initialization (or a restored FMU state) was refused:
                         every step is refused with the reason, until reset
``TERMINATED``           terminated: outputs may be read, no step is taken
=======================  ===================================================

Standard library and the grid's time rule (:mod:`furuta_model.grid`, which every
FMU embeds) only.
"""

from __future__ import annotations

from enum import Enum

from furuta_model.grid import same_time


class Lifecycle(Enum):
    """Where a slave is in its life (module docstring)."""

    INSTANTIATED = "instantiated"
    STEPPING = "stepping"
    REFUSED = "refused"
    TERMINATED = "terminated"

    @property
    def before_initialization(self) -> bool:
        """True until initialization mode is left: fixed parameters may be set."""
        return self is Lifecycle.INSTANTIATED


#: Why a slave that has not been initialized refuses to step.
NOT_INITIALIZED = "not initialized"
#: Why a terminated slave refuses to step.
TERMINATED = "terminated"
#: Why a set of the fixed parameter ``name`` is refused once initialization has ended
#: (FMI forbids it), in every edition.
FIXED_PARAMETER = "{name} is a fixed parameter: it can be set before initialization ends"
#: What a refused set says after its problem: it sets nothing.
NOTHING_SET = "; nothing set"
#: The causalities of the variables FMI lets a master set.
SETTABLE = ("parameter", "input")


def set_problem(name: str, causality: str, before_initialization: bool) -> str:
    """Why the variable ``name`` of ``causality`` cannot be set now ("" if it can): FMI lets
    a master set parameters and inputs, and the (fixed) parameters only until
    initialization ends."""
    if causality not in SETTABLE:
        return f"{name} ({causality}) cannot be set"
    if causality == "parameter" and not before_initialization:
        return FIXED_PARAMETER.format(name=name)
    return ""


def time_problem(current_time: float, own_time: float) -> str:
    """Why ``currentCommunicationPoint`` is refused ("" if it equals the FMU's time)."""
    # Equal as the grid's time rule has it (furuta_model.grid): masters that compute
    # t_k = t0 + k h differ from t_{k-1} + h by a few ulp, a skipped step by a whole step.
    if same_time(current_time, own_time):
        return ""
    return (
        f"currentCommunicationPoint {current_time!r} s is not the FMU's time "
        f"{own_time!r} s (steps must be contiguous)"
    )


__all__ = [
    "FIXED_PARAMETER",
    "Lifecycle",
    "NOTHING_SET",
    "NOT_INITIALIZED",
    "SETTABLE",
    "TERMINATED",
    "set_problem",
    "time_problem",
]
