"""The value types of the command line's flags: each parses one flag's text or raises
argparse's ArgumentTypeError, which the parser reports as a one-line usage error."""

from __future__ import annotations

import argparse
import math

from furuta_model import parameter_names

#: The ``--controller-param`` value that lists the parameters instead.
HELP = "help"


def plant_assignment(text: str) -> tuple[str, float]:
    """``NAME=VALUE`` of a plant parameter."""
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    if name not in parameter_names():
        raise argparse.ArgumentTypeError(
            f"unknown plant parameter {name!r}; known: {', '.join(parameter_names())}"
        )
    try:
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name}: {value!r} is not a number") from None


def controller_param(text: str) -> tuple[str, str]:
    if text.strip() == HELP:
        return HELP, ""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE (or 'help'), got {text!r}")
    return name.strip(), value.strip()


def from_spec(parse):
    """An argparse ``type`` that reports a SweepSpecError's message as is."""

    def convert(text):
        from cosim.studies.sweep import SweepSpecError

        try:
            return parse(text)
        except SweepSpecError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return convert


def controller_list(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(","))
    if not text.strip() or any(not n for n in names):
        raise argparse.ArgumentTypeError(f"empty name in {text!r}")
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"repeated controller in {text!r}")
    return names


def count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def positive_count(text: str) -> int:
    value = count(text)
    if value < 1:
        raise argparse.ArgumentTypeError(
            f"must be >= 1, got {value} (leave the flag out for exact angles)"
        )
    return value


def nonnegative(unit: str):
    """An argparse ``type``: a finite number >= 0 in ``unit``."""

    def convert(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (math.isfinite(value) and value >= 0.0):
            raise argparse.ArgumentTypeError(f"must be finite and >= 0 [{unit}], got {text}")
        return value

    return convert


def float_list(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a list of numbers") from None


def starts(text: str) -> int:
    value = count(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def name_list(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(","))
    if any(not n for n in names):
        raise argparse.ArgumentTypeError(f"empty name in {text!r}")
    return names
