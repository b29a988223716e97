"""The damped Furuta pendulum FMU: its variable table and what its FMI calls do.

May import the standard library, :mod:`furuta_fmi` and :mod:`furuta_model`.
"""

from .variables import TABLE, start_values

#: What the build makes of this folder (fmu_src.packaging.models, read as a literal):
#: the slaves are PlantModel (model.py) with each FMI version's adapter and embed
#: furuta_model; the native C is generated from furuta_model's physics
#: (fmu_src.packaging.native.generate.plant_model).
BUILD = {
    "model": "PlantModel",
    "embeds": ("furuta_model",),
    "pythonfmu": {2: ("co-simulation",), 3: ("co-simulation", "model-exchange")},
    "native": {2: ("co-simulation", "model-exchange"), 3: ("co-simulation", "model-exchange")},
    "native_source": {
        "generator": "plant",
        "package": "furuta_model",
        "modules": ("furuta_model.dynamics", "furuta_model.integrator"),
        "parameters": "PendulumParameters",
    },
}

__all__ = ["TABLE", "start_values"]
