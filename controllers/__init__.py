"""Sliding mode controllers (SMC) with an RBF neural compensator (SMC+ANN).

May import only the plant's model package :mod:`furuta_model` and the standard library.

Pure Python: the controller FMU packages it alongside the model package.
"""

from .protocol import (Column, Control, ControlDivergence, ParameterInfo, logged_columns,
                       make_parameters, parameter_table)
from .smc import (ControlOutput, ControllerError, ControllerGains, SingularControlError,
                  SlidingModeController, Variant, gain_info, gain_names, sat, sgn)

__all__ = ["Column", "Control", "ControlDivergence", "ParameterInfo", "logged_columns",
           "make_parameters",
           "parameter_table", "ControlOutput", "ControllerError", "ControllerGains", "SingularControlError",
           "SlidingModeController", "Variant", "gain_info", "gain_names", "sat", "sgn"]
