"""Parameter estimation from a recording of a rig: ``python -m cosim identify``,
``cosim.identify(...)``.

May import :mod:`cosim` (the plant drivers, the result files), furuta_model,
numpy, scipy (inside the fit, on use: the ``studies`` extra) and matplotlib
(inside the figure, on use).

=====================  ======================================================
:mod:`.recording`      the CSV: columns, signs, offsets, its refusals
:mod:`.simulate`       the recording's experiment through the plant FMU
:mod:`.fit`            least squares over growing horizons, multi-start,
                       both arm signs
:mod:`.analysis`       identifiability (the Jacobian's singular values),
                       standard errors, correlations, the terms a ... e
:mod:`.output`         FIT.json (written and read back), figure, summary
:mod:`.estimate`       :func:`identify`, the whole of it
=====================  ======================================================
"""

from __future__ import annotations

from .estimate import IdentifiabilityWarning, identify
from .fit import DEFAULT_FIT, FITTABLE, FitOptions, FitSettingError
from .output import FitFileError, around, plant_axes, read_fit, summary
from .recording import ColumnMap, Recording, RecordingError, read_recording

__all__ = [
    "ColumnMap",
    "DEFAULT_FIT",
    "FITTABLE",
    "FitFileError",
    "FitOptions",
    "FitSettingError",
    "IdentifiabilityWarning",
    "Recording",
    "RecordingError",
    "around",
    "identify",
    "plant_axes",
    "read_fit",
    "read_recording",
    "summary",
]
