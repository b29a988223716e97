"""The grid's axes: the errors of a sweep, the settings a sweep may vary (their
names) and the parsing of ``--grid NAME=...`` and ``--controllers LIST``.

May import what :mod:`cosim.studies.sweep` may; the specification
(:mod:`.spec`, whose docstring lists the axis names) is built from these.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from furuta_model import UNCERTAIN_PARAMETERS, parameter_names

from cosim import registry
from cosim.config import SCENARIO_KEYS, SENSOR_KEYS


class SweepSpecError(ValueError):
    """A sweep specification is invalid, or does not match the file to resume."""


class SweepError(RuntimeError):
    """The sweep could not be carried out (cluster unreachable or lost)."""


PLANT_PREFIX = "plant."
MODEL_ERROR_PREFIX = "model_error."
#: Axis and column of the Monte Carlo bound E.
ERROR_BOUND = "param_error_max"

_SCENARIO_SETTINGS = tuple(k for k in SCENARIO_KEYS if k != "controller")
_SENSOR_SETTINGS = tuple(SENSOR_KEYS)
_PLANT_AXES = tuple(PLANT_PREFIX + n for n in parameter_names())
_MODEL_ERROR_AXES = tuple(MODEL_ERROR_PREFIX + n for n in UNCERTAIN_PARAMETERS)


def axis_names(monte_carlo: bool) -> tuple[str, ...]:
    """The names accepted by ``--grid`` (with or without Monte Carlo)."""
    if monte_carlo:
        return (*_SCENARIO_SETTINGS, *_SENSOR_SETTINGS, *_PLANT_AXES, ERROR_BOUND)
    return (*_SCENARIO_SETTINGS, *_SENSOR_SETTINGS, *_PLANT_AXES, *_MODEL_ERROR_AXES)


@dataclass(frozen=True)
class GridAxis:
    """One axis of the grid: a setting name and its values, in order."""

    name: str
    values: tuple[float, ...]


def axis_value(name: str, text: str) -> float:
    """The finite number ``text`` of the axis ``name`` (SweepSpecError naming it otherwise)."""
    try:
        value = float(text)
    except ValueError:
        raise SweepSpecError(f"{name}: {text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise SweepSpecError(f"{name}: {text.strip()!r} is not a finite number")
    return value


def check_axis_name(name: str, extra: tuple[str, ...] = ()) -> None:
    """Refuse an axis name that is not a setting (nor one of ``extra``), with a hint."""
    known = (
        *_SCENARIO_SETTINGS,
        *_SENSOR_SETTINGS,
        *_PLANT_AXES,
        *_MODEL_ERROR_AXES,
        ERROR_BOUND,
        *extra,
    )
    if name in known:
        return
    if name == "controller":
        raise SweepSpecError("controller is not a grid axis: use --controllers")
    hint = ""
    for candidate in (name.replace("-", "_"), PLANT_PREFIX + name):
        if candidate in known:
            hint = f" (did you mean {candidate!r}?)"
            break
    raise SweepSpecError(f"unknown sweep setting {name!r}{hint}; known: {', '.join(known)}")


def parse_grid(text: str, extra_names: tuple[str, ...] = ()) -> GridAxis:
    """Parse ``NAME=START:STOP:COUNT`` (inclusive, evenly spaced) or ``NAME=v1,v2,...``.

    ``extra_names``: the controllers' parameters that may be axes too.

    Raises
    ------
    SweepSpecError
        On an unknown name, a malformed or non-finite value, COUNT < 1, an
        empty range or list, or a repeated value; the message names the axis.
    """
    name, sep, spec = text.partition("=")
    name, spec = name.strip(), spec.strip()
    if not sep or not name:
        raise SweepSpecError(f"{text!r}: expected NAME=START:STOP:COUNT or NAME=v1,v2,...")
    check_axis_name(name, tuple(extra_names))
    if not spec:
        raise SweepSpecError(f"{name}: empty range")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise SweepSpecError(f"{name}={spec}: a range is START:STOP:COUNT")
        start, stop = axis_value(name, parts[0]), axis_value(name, parts[1])
        try:
            count = int(parts[2])
        except ValueError:
            raise SweepSpecError(
                f"{name}: COUNT {parts[2].strip()!r} is not a whole number"
            ) from None
        if count < 1:
            raise SweepSpecError(f"{name}: COUNT must be >= 1, got {count}")
        if count == 1 and start != stop:
            raise SweepSpecError(f"{name}: COUNT = 1 needs START = STOP (or list the value)")
        if count > 1 and start == stop:
            raise SweepSpecError(f"{name}: empty range {start:g}:{stop:g} with COUNT = {count}")
        values = tuple(float(v) for v in np.linspace(start, stop, count))
    else:
        items = spec.split(",")
        if any(not item.strip() for item in items):
            raise SweepSpecError(f"{name}: empty value in the list {spec!r}")
        values = tuple(axis_value(name, item) for item in items)
    if len(set(values)) != len(values):
        raise SweepSpecError(f"{name}: repeated value in {spec!r}")
    return GridAxis(name, values)


def parse_controllers(text: str) -> tuple[str, ...]:
    """Parse ``smc-sat,lqr,my.py:Mine``: controllers of :mod:`cosim.registry`, none repeated.

    Returns the names in :func:`cosim.registry.canonical_name` form.
    """
    names = tuple(n.strip() for n in text.split(","))
    if not text.strip() or any(not n for n in names):
        raise SweepSpecError(f"--controllers: empty name in {text!r}")
    try:
        names = tuple(registry.canonical_name(n) for n in names)
        for n in names:
            registry.controller_class(n)
    except registry.ControllerSpecError as exc:
        raise SweepSpecError(str(exc)) from None
    if len(set(names)) != len(names):
        raise SweepSpecError(f"--controllers: repeated controller in {text!r}")
    return names
