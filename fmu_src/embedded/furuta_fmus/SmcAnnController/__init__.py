"""The sliding mode controller FMU: its variable table and what its FMI calls do.

May import the standard library, :mod:`furuta_fmi`, :mod:`furuta_model` and :mod:`controllers`.
"""

from .variables import MODEL_PARAMETERS, TABLE, parameter_values

#: What the build makes of this folder (fmu_src.packaging.models, read as a literal):
#: the slave is ControllerModel (model.py) with the FMI 2.0 adapter and embeds the
#: controllers and furuta_model; the native C is generated from the control law
#: (fmu_src.packaging.native.controller).
BUILD = {
    "model": "ControllerModel",
    "embeds": ("controllers", "furuta_model"),
    "pythonfmu": {2: ("co-simulation",)},
    "native": {2: ("co-simulation",), 3: ("co-simulation",)},
    "native_source": {"generator": "controller"},
}

__all__ = ["MODEL_PARAMETERS", "TABLE", "parameter_values"]
