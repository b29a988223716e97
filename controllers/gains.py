"""The gains of the sliding mode controllers: :class:`ControllerGains` and their rules.

Defaults: the paper's (:data:`furuta_model.paper.GAINS`).  Its own module so that
:mod:`controllers.law` (the control law) and :mod:`controllers.smc` (the controller)
both read it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from furuta_model import paper


class ControllerError(ValueError):
    """A controller gain or setting is invalid."""


def _gain(name: str, description: str, unit: str, rule: str) -> float:
    """The gain field ``name``: the paper's published value is its default."""
    return field(
        default=paper.GAINS[name], metadata={"description": description, "unit": unit, "rule": rule}
    )


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the sliding mode controller; defaults: the paper's
    (:data:`furuta_model.paper.GAINS`).

    Raises
    ------
    ControllerError
        If a gain is not finite or outside its range; the message names it.
    """

    alpha_a: float = _gain("alpha_a", "weight of the base rate error in s", "s", "nonzero")
    alpha_u: float = _gain("alpha_u", "weight of the pendulum rate error in s", "s", "any")
    lambda_a: float = _gain("lambda_a", "weight of the base angle error in s", "1", "any")
    lambda_u: float = _gain("lambda_u", "weight of the pendulum angle error in s", "1", "any")
    phi: float = _gain("phi", "boundary layer width of sat(s/phi)", "rad", "positive")
    psi: float = _gain("psi", "scale of the RBF widths", "rad", "positive")
    zeta: float = _gain("zeta", "margin of the switching gain kappa", "rad/s", "nonnegative")
    delta: float = _gain("delta", "uncertainty bound in kappa", "rad/s", "nonnegative")
    eta: float = _gain("eta", "learning rate of the RBF weights", "1/s2", "nonnegative")

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
            ):
                raise ControllerError(f"gain {f.name} must be a finite number, got {value!r}")
            rule = f.metadata["rule"]
            if rule == "positive" and value <= 0.0:
                raise ControllerError(f"gain {f.name} must be > 0, got {value!r}")
            if rule == "nonnegative" and value < 0.0:
                raise ControllerError(f"gain {f.name} must be >= 0, got {value!r}")
            if rule == "nonzero" and value == 0.0:
                raise ControllerError(f"gain {f.name} must be nonzero, got {value!r}")


def gain_info(name: str) -> dict:
    """Default, unit, description and rule of one gain."""
    for f in fields(ControllerGains):
        if f.name == name:
            return {"default": f.default, **f.metadata}
    raise ControllerError(f"unknown gain {name!r}")


def gain_names() -> tuple[str, ...]:
    """Names of the fields of :class:`ControllerGains`, in declaration order."""
    return tuple(f.name for f in fields(ControllerGains))


__all__ = ["ControllerError", "ControllerGains", "gain_info", "gain_names"]
