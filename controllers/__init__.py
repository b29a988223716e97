"""Sliding mode controllers (SMC) with an RBF neural compensator (SMC+ANN).

Pure Python; depends only on the plant's model package :mod:`furuta_model`.
"""

from .smc import (ControlOutput, ControllerError, ControllerGains, SingularControlError,
                  SlidingModeController, Variant, gain_info, gain_names, sat, sgn)

__all__ = ["ControlOutput", "ControllerError", "ControllerGains", "SingularControlError",
           "SlidingModeController", "Variant", "gain_info", "gain_names", "sat", "sgn"]
