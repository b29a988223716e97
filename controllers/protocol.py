"""The controller protocol: what the master calls, when, and what it expects back.

A controller is a class.  The master (:mod:`cosim.loop`) uses it so:

1. **Parameters.** ``Class.Parameters`` (optional) is a frozen dataclass of
   the controller's parameters: each field's default is the parameter's
   default, ``metadata={"unit": ..., "description": ...}`` its unit and
   meaning.  The master reads names, defaults and units from it
   (:func:`parameter_table`) to list them and to check ``NAME=VALUE``
   settings before any run; the dataclass's ``__post_init__`` may refuse a
   value by raising ``ValueError`` (its message is shown as it is).
2. **Construction**, once per run before the first communication point:
   ``Class.from_scenario(scenario, params)`` if the class defines it, else
   ``Class(scenario, params)``; ``params`` is an instance of ``Parameters``
   (None without it).  ``scenario`` is the run's
   :class:`cosim.config.Scenario`; a controller uses
   ``scenario.controller_model()`` (its model of the plant: the estimated
   parameters, no damping), ``scenario.step`` (the sampling period = the
   communication step [s]) and ``scenario.theta1_ref`` [rad].  A
   ``ValueError`` raised here is a refused setting (``run``: exit status 2).
3. **One call per communication point** t_k = k h, k = 0..N:
   ``step(y)`` with the measured outputs
   ``y = (theta1 [rad], theta2 [rad], omega1 [rad/s], omega2 [rad/s])`` at
   t_k.  It returns the torque u_k [N.m] that the plant holds over
   [t_k, t_k + h): a float, or an object with a ``tau`` attribute (such as
   :class:`Control`) and one attribute per logged column (one it lacks, or
   every one when it returns a float, is logged empty).  ``step`` is not
   called at a row where the run has already diverged (an output not finite
   or |theta2| > pi/2), nor after the last row.
4. **Logged columns.** ``Class.columns`` (optional) is a tuple of
   :class:`Column`: the values the controller logs besides the torque, in
   the order of the CSV's columns after ``tau`` (the SMC variants: ``s``,
   ``d_hat``, ``kappa``).  The object ``step`` returns has an attribute of
   each name.
5. **Divergence**: ``step`` raises :class:`ControlDivergence` (for example
   :class:`~controllers.smc.SingularControlError`) when it cannot compute a
   torque at this state; the run ends there as diverged, with the reason
   logged.  Any other exception is a failure of the controller (exit status 1).
6. **Full circle** (optional class attribute ``full_circle``, default
   False): a controller with ``full_circle = True`` handles the pendulum all
   the way round (the swing-up from hanging,
   :class:`~controllers.swingup.SwingUpController`): the master does not end
   its run at |theta2| > pi/2, only at an output that is not finite or at a
   :class:`ControlDivergence`; theta2 reaches it unwrapped (the controller
   wraps what it needs).  The paper's controllers keep the rule
   (:func:`handles_full_circle`).

The built-in variants (:class:`~controllers.smc.SlidingModeController` for
``smc-sgn``, ``smc-sat``, ``smc-ann``; ``lqr`` in :mod:`controllers.lqr`) are such
classes.  Standard library only: this module goes into the controller FMU.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple


class ControlDivergence(ArithmeticError):
    """The controller cannot compute a torque at this state: the run diverges here."""


class Control(NamedTuple):
    """What a controller that logs nothing else returns at one communication point."""

    tau: float  #: torque on the base [N.m]


class Column(NamedTuple):
    """A value a controller logs besides the torque (a CSV column, an FMU output)."""

    name: str
    unit: str
    description: str


def logged_columns(cls) -> tuple[Column, ...]:
    """The columns controller class ``cls`` logs besides ``tau`` (empty if it declares none).

    Raises
    ------
    TypeError
        If ``cls.columns`` is not a tuple of :class:`Column` with distinct
        names other than ``tau``.
    """
    columns = getattr(cls, "columns", ())
    if not isinstance(columns, tuple) or not all(isinstance(c, Column) for c in columns):
        raise TypeError(f"{cls.__name__}.columns must be a tuple of controllers.Column")
    names = [c.name for c in columns]
    if "tau" in names or len(set(names)) != len(names):
        raise TypeError(f"{cls.__name__}.columns must have distinct names other than tau")
    return columns


def handles_full_circle(cls) -> bool:
    """True if controller class ``cls`` declares ``full_circle = True`` (rule 6).

    Only ``True`` itself declares it: a truthy value that is not a bool is
    more likely a mistake than a promise to handle the full circle.
    """
    return getattr(cls, "full_circle", False) is True


class ParameterInfo(NamedTuple):
    """One parameter of a controller, as read from its ``Parameters`` dataclass."""

    name: str
    default: object
    unit: str
    description: str


def parameter_table(cls) -> tuple[ParameterInfo, ...]:
    """The parameters of controller class ``cls`` (empty if it declares none).

    Raises
    ------
    TypeError
        If ``cls.Parameters`` is not a dataclass, or a field has no default.
    """
    params = getattr(cls, "Parameters", None)
    if params is None:
        return ()
    if not (isinstance(params, type) and dataclasses.is_dataclass(params)):
        raise TypeError(f"{cls.__name__}.Parameters must be a dataclass")
    out = []
    for f in dataclasses.fields(params):
        if f.default is dataclasses.MISSING:
            raise TypeError(f"{cls.__name__}.Parameters.{f.name} has no default")
        out.append(
            ParameterInfo(
                f.name,
                f.default,
                str(f.metadata.get("unit", "")),
                str(f.metadata.get("description", "")),
            )
        )
    return tuple(out)


def _convert(info: ParameterInfo, value):
    """``value`` (a number or its text) as the type of the parameter's default."""
    kind = type(info.default)
    if kind is bool:
        if isinstance(value, str):
            text = value.strip().lower()
            if text in ("1", "true", "yes"):
                return True
            if text in ("0", "false", "no"):
                return False
            raise ValueError(f"{info.name}: {value!r} is not a boolean")
        return bool(value)
    if kind is int:
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{info.name}: {value!r} is not a whole number") from None
        if not number.is_integer():
            raise ValueError(f"{info.name}: {value!r} is not a whole number")
        return int(number)
    if kind is float:
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{info.name}: {value!r} is not a number") from None
        if not math.isfinite(number):
            raise ValueError(f"{info.name}: {value!r} is not a finite number")
        return number
    return value


def make_parameters(cls, values: dict):
    """The ``Parameters`` instance of ``cls`` with ``values`` (names to numbers or text).

    Raises
    ------
    ValueError
        On an unknown name, a value of the wrong kind or one the dataclass refuses.
    """
    table = {p.name: p for p in parameter_table(cls)}
    unknown = [n for n in values if n not in table]
    if unknown:
        known = ", ".join(table) or "none"
        raise ValueError(f"unknown parameter {unknown[0]!r} of {cls.__name__}; known: {known}")
    if getattr(cls, "Parameters", None) is None:
        return None
    converted = {n: _convert(table[n], v) for n, v in values.items()}
    try:
        return cls.Parameters(**converted)
    except TypeError as exc:
        raise ValueError(f"{cls.__name__}: {exc}") from None
