"""Sliding mode controllers (SMC) with an RBF neural compensator (SMC+ANN), and the swing-up.

May import only the plant's model package :mod:`furuta_model` and the standard library.

Pure Python: the controller FMU packages it alongside the model package.
"""

from .protocol import (Column, Control, ControlDivergence, ParameterInfo, handles_full_circle,
                       logged_columns, make_parameters, parameter_table)
from .smc import (ControlOutput, ControllerError, ControllerGains, SingularControlError,
                  SlidingModeController, Variant, gain_info, gain_names, sat, sgn)
from .swingup import (SwingUpController, SwingUpError, SwingUpOutput, SwingUpParameters,
                      wrap_angle)

__all__ = ["Column", "Control", "ControlDivergence", "ParameterInfo", "handles_full_circle",
           "logged_columns", "make_parameters",
           "parameter_table", "ControlOutput", "ControllerError", "ControllerGains", "SingularControlError",
           "SlidingModeController", "Variant", "gain_info", "gain_names", "sat", "sgn",
           "SwingUpController", "SwingUpError", "SwingUpOutput", "SwingUpParameters",
           "wrap_angle"]
