"""Sliding mode controllers (SMC) with an RBF neural compensator (SMC+ANN), the LQR and the
swing-up.

May import only the plant's model package :mod:`furuta_model` and the standard library
(the LQR's design imports numpy and scipy inside its functions, never at a module's top).

Pure Python: the controller FMU packages it alongside the model package.
"""

from .lqr import LQR, LqrController, LqrWeights, design_gain, linearise_upright
from .protocol import (
    Column,
    Control,
    ControlDivergence,
    ParameterInfo,
    handles_full_circle,
    logged_columns,
    make_parameters,
    parameter_table,
)
from .smc import (
    ControllerError,
    ControllerGains,
    ControlOutput,
    SingularControlError,
    SlidingModeController,
    Variant,
    gain_info,
    gain_names,
    sat,
    sgn,
)
from .swingup import (
    CATCH_GAINS,
    CATCH_NAMES,
    CATCH_WEIGHTS,
    SWINGUP,
    SwingUpController,
    SwingUpError,
    SwingUpOutput,
    SwingUpParameters,
    build_catch,
    wrap_angle,
)

__all__ = [
    "Column",
    "Control",
    "ControlDivergence",
    "ParameterInfo",
    "handles_full_circle",
    "logged_columns",
    "make_parameters",
    "parameter_table",
    "ControlOutput",
    "ControllerError",
    "ControllerGains",
    "SingularControlError",
    "SlidingModeController",
    "Variant",
    "gain_info",
    "gain_names",
    "sat",
    "sgn",
    "LQR",
    "LqrController",
    "LqrWeights",
    "design_gain",
    "linearise_upright",
    "CATCH_GAINS",
    "CATCH_NAMES",
    "CATCH_WEIGHTS",
    "SWINGUP",
    "SwingUpController",
    "SwingUpError",
    "SwingUpOutput",
    "SwingUpParameters",
    "build_catch",
    "wrap_angle",
]
