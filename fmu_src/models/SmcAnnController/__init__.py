"""The sliding mode controller FMU: its variable table and what its FMI calls do.

May import the standard library, :mod:`furuta_fmi`, :mod:`furuta_model` and :mod:`controllers`.
"""

from .variables import MODEL_PARAMETERS, TABLE, parameter_values

__all__ = ["MODEL_PARAMETERS", "TABLE", "parameter_values"]
