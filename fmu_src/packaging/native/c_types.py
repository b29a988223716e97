"""What the C generator's values are: their types, and C literals of Python values."""

from __future__ import annotations

import math
from dataclasses import dataclass


class TranslationError(ValueError):
    """The model's Python uses a construct the C generator does not translate."""


# -- types ------------------------------------------------------------------------


@dataclass(frozen=True)
class Tuple:
    """A tuple of ``size`` floats: a C array."""

    size: int


@dataclass(frozen=True)
class Function:
    """A module-level function passed as a value (specialised at the call)."""

    name: str


DOUBLE, INT, BOOL, PARAMS = "double", "long long", "bool", "params"
#: Calls of ``math`` and their C names; the value is (C function, result type).
MATH = {
    "sin": ("sin", DOUBLE),
    "cos": ("cos", DOUBLE),
    "tan": ("tan", DOUBLE),
    "tanh": ("tanh", DOUBLE),
    "exp": ("exp", DOUBLE),
    "log": ("log", DOUBLE),
    "sqrt": ("sqrt", DOUBLE),
    "isfinite": ("isfinite", BOOL),
    "ceil": ("(long long)ceil", INT),
    "floor": ("(long long)floor", INT),
}


def c_double(value: float) -> str:
    """``value`` as a C literal that reads back to the same double."""
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "(-INFINITY)"
    text = repr(float(value))
    return f"({text})" if text.startswith("-") else text


def c_string(text: str) -> str:
    """``text`` as a C string literal."""
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    if not escaped.isascii():
        raise TranslationError(f"string {text!r} is not ASCII")
    return f'"{escaped}"'


__all__ = [
    "BOOL",
    "DOUBLE",
    "Function",
    "INT",
    "MATH",
    "PARAMS",
    "TranslationError",
    "Tuple",
    "c_double",
    "c_string",
]
