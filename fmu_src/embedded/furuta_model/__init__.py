"""Damped Furuta pendulum: parameters, equations of motion, integrator and the paper's experiment.

May import only the standard library: it is embedded in both FMUs.

Its name is unique on purpose: a pythonfmu FMU runs in its host's
``sys.modules``, so two FMUs whose modules share a name would run one copy.
"""

from . import paper
from .dynamics import (
    accelerations,
    applied_torque,
    dynamics,
    energy,
    equations_of_motion,
    generalized_forces,
    mass_matrix,
    solve_mass,
)
from .grid import TIME_TOLERANCE, same_step, same_time, whole_steps
from .integrator import MAX_SUBSTEP, advance, rk4_step, substep_count
from .parameters import (
    INPUT_INFO,
    RANGES,
    STATE_INFO,
    UNCERTAIN_PARAMETERS,
    UNMODELLED_PARAMETERS,
    ParameterError,
    PendulumParameters,
    PendulumState,
    Range,
    check_state,
    controller_model,
    model_parameter_names,
    parameter_info,
    parameter_names,
)

__all__ = [
    "accelerations",
    "applied_torque",
    "dynamics",
    "energy",
    "equations_of_motion",
    "generalized_forces",
    "mass_matrix",
    "solve_mass",
    "TIME_TOLERANCE",
    "same_step",
    "same_time",
    "whole_steps",
    "MAX_SUBSTEP",
    "advance",
    "rk4_step",
    "substep_count",
    "INPUT_INFO",
    "RANGES",
    "STATE_INFO",
    "UNCERTAIN_PARAMETERS",
    "UNMODELLED_PARAMETERS",
    "ParameterError",
    "PendulumParameters",
    "PendulumState",
    "Range",
    "check_state",
    "controller_model",
    "model_parameter_names",
    "paper",
    "parameter_info",
    "parameter_names",
]
