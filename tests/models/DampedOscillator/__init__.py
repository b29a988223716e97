"""A damped oscillator, m x'' + c x' + k x = F: the second model, a folder of the tests.

May import the standard library and :mod:`furuta_fmi`.  It proves that a model is a
folder: ``tests/models/test_model_folder.py`` copies it into a staged copy of the
tree's models package and builds it by the same pipeline as the shipped FMUs.  It
does not ship.
"""

from .variables import TABLE

#: What the build makes of this folder (fmu_src.packaging.models, read as a literal).
BUILD = {
    "model": "OscillatorModel",
    "embeds": (),
    "pythonfmu": {2: ("co-simulation",), 3: ("co-simulation", "model-exchange")},
    "native": {2: ("co-simulation", "model-exchange"), 3: ("co-simulation", "model-exchange")},
    "native_source": {
        "generator": "plant",
        "package": "furuta_fmus.DampedOscillator.physics",
        "modules": ("furuta_fmus.DampedOscillator.physics",),
        "parameters": "OscillatorParameters",
    },
}

__all__ = ["BUILD", "TABLE"]
