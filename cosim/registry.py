"""The controllers the master can run: the built-in names and plug-in classes.

A controller is named by

* a built-in name of :data:`BUILTINS`: ``smc-sgn``, ``smc-sat``, ``smc-ann``
  (:class:`controllers.SlidingModeController`), ``lqr``
  (:class:`controllers.LqrController`) or ``swingup`` (the swing-up from
  hanging, :class:`controllers.SwingUpController`);
* ``PATH.py:ClassName``: the class ``ClassName`` defined in the Python file
  ``PATH.py`` (a relative path is taken from the current directory and stored
  absolute, so that sweep workers find the same file);
* ``package.module:ClassName``: a class of an importable module.

Every one follows :mod:`controllers.protocol`.  A plug-in class is checked
when it is named (it must define ``step``, its ``Parameters`` must be a
dataclass with defaults, its ``columns`` a tuple of :class:`controllers.Column`)
and its outputs are checked at every step (a float or an object with ``tau``
and the logged columns); the built-ins are called directly, the loop's hot
path is theirs.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import operator
import sys
from pathlib import Path
from typing import NamedTuple

from controllers import (
    LQR,
    SWINGUP,
    ControlDivergence,
    LqrController,
    SlidingModeController,
    SwingUpController,
    Variant,
    handles_full_circle,
    logged_columns,
    make_parameters,
    parameter_table,
)


class Builtin(NamedTuple):
    """A built-in controller: its class and its title in tables and plots."""

    cls: type
    title: str


#: The built-in controllers by name, in the order of the tables and plots.
BUILTINS = {
    Variant.SMC_SGN.value: Builtin(SlidingModeController, "SMC (sgn)"),
    Variant.SMC_SAT.value: Builtin(SlidingModeController, "SMC (sat)"),
    Variant.SMC_ANN.value: Builtin(SlidingModeController, "SMC+ANN"),
    LQR: Builtin(LqrController, "LQR"),
    SWINGUP: Builtin(SwingUpController, "swing-up"),
}
#: The sliding mode variants' names (their parameters are the gains).
SMC_NAMES = tuple(v.value for v in Variant)

_NAN = float("nan")


class ControllerSpecError(ValueError):
    """A controller name, class or parameter cannot be used; the message says why."""


class ControllerFailure(RuntimeError):
    """A plug-in controller raised an exception other than ControlDivergence in a run."""


def is_smc(name: str) -> bool:
    """True for the three sliding mode variants (their parameters are the gains)."""
    return name in SMC_NAMES


def canonical_name(name: str) -> str:
    """The name under which a scenario stores the controller ``name``.

    Built-in names and ``module:Class`` stay; ``PATH.py:Class`` gets an
    absolute path.

    Raises
    ------
    ControllerSpecError
        On an unknown built-in name or a malformed ``...:Class``.
    """
    name = str(getattr(name, "value", name)).strip()  # a Variant gives its value
    if name in BUILTINS:
        return name
    target, sep, cls = name.rpartition(":")
    if not sep or not target or not cls.isidentifier():
        raise ControllerSpecError(
            f"unknown controller {name!r}; a controller (--controller) is one of "
            f"{', '.join(BUILTINS)}, or PATH.py:ClassName, or package.module:ClassName"
        )
    if target.endswith(".py"):
        return f"{Path(target).expanduser().resolve()}:{cls}"
    return name


def label(name: str) -> str:
    """A short name of the controller: the built-in name, or the class name of a plug-in."""
    return name if name in BUILTINS else name.rpartition(":")[2]


def title(name: str) -> str:
    """The controller's title in tables and plots: a built-in's own (``SMC+ANN``), else its
    label."""
    builtin = BUILTINS.get(name)
    return label(name) if builtin is None else builtin.title


@functools.cache
def controller_class(name: str) -> type:
    """The class of the controller ``name`` (:func:`canonical_name` form); loaded once.

    Raises
    ------
    ControllerSpecError
        If the file or module cannot be loaded, does not define the class, or
        the class does not follow the protocol.
    """
    if name in BUILTINS:
        return BUILTINS[name].cls
    target, _, cls_name = canonical_name(name).rpartition(":")
    if target.endswith(".py"):
        module = _load_file(Path(target))
    else:
        try:
            module = importlib.import_module(target)
        except ImportError as exc:
            raise ControllerSpecError(
                f"cannot import controller module {target!r}: {exc}"
            ) from None
    cls = getattr(module, cls_name, None)
    if cls is None:
        raise ControllerSpecError(f"{target} does not define {cls_name!r}")
    if not isinstance(cls, type):
        raise ControllerSpecError(f"{target}:{cls_name} is not a class")
    if not callable(getattr(cls, "step", None)):
        raise ControllerSpecError(
            f"{target}:{cls_name} has no step(y) method (see controllers.protocol)"
        )
    try:
        parameter_table(cls)
        logged_columns(cls)
    except TypeError as exc:
        raise ControllerSpecError(f"{target}:{cls_name}: {exc}") from None
    return cls


def _load_file(path: Path):
    if not path.is_file():
        raise ControllerSpecError(f"controller file not found: {path}")
    # A name of its own per file, so that two plug-ins called alike do not collide.
    module_name = "cosim_plugin_" + hashlib.sha256(str(path).encode()).hexdigest()[:12]
    if module_name in sys.modules:
        return sys.modules[module_name]
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module  # dataclasses look their module up while it runs
    try:
        spec.loader.exec_module(module)
    # A user's file can fail in any way while it runs; report it as one line.
    except Exception as exc:  # noqa: BLE001
        del sys.modules[module_name]
        raise ControllerSpecError(
            f"cannot load controller file {path}: {type(exc).__name__}: {exc}"
        ) from None
    return module


def parameters(name: str):
    """The parameter table of controller ``name`` (:class:`controllers.ParameterInfo` rows)."""
    return parameter_table(controller_class(canonical_name(name)))


def columns(name: str) -> tuple[str, ...]:
    """Names of the columns controller ``name`` logs besides ``tau`` (its ``columns``)."""
    return tuple(c.name for c in logged_columns(controller_class(canonical_name(name))))


def full_circle(name: str) -> bool:
    """True if controller ``name`` handles the full circle (:mod:`controllers.protocol`)."""
    return handles_full_circle(controller_class(canonical_name(name)))


def check_parameters(name: str, values: dict):
    """The ``Parameters`` instance of ``name`` with ``values``; ControllerSpecError if refused."""
    cls = controller_class(canonical_name(name))
    try:
        return make_parameters(cls, values)
    except ValueError as exc:
        raise ControllerSpecError(f"controller {label(name)}: {exc}") from None


def parameter_help(name: str, values=None, source: str = "") -> str:
    """The parameters of controller ``name`` as a table of text (for ``--controller-param help``).

    ``values``: the controller's ``Parameters`` instance of a run; its value
    of each parameter is shown beside the default, ``source`` (e.g. ``preset
    demo``) says where the values come from.
    """
    rows = parameters(name)
    if not rows:
        return f"controller {label(name)} has no parameters"
    width = max(len(r.name) for r in rows)
    where = (
        ""
        if values is None
        else f", with the values of this command line{f' ({source})' if source else ''}"
    )
    lines = [f"parameters of controller {label(name)} (--controller-param NAME=VALUE){where}:"]
    for r in rows:
        unit = f"[{r.unit}]" if r.unit else ""
        value = f"value {getattr(values, r.name)!r:<8} " if values is not None else ""
        lines.append(
            f"  {r.name:<{width}}  {value}default {r.default!r:<8} {unit:<12} {r.description}"
        )
    return "\n".join(lines)


def value_reader(name: str):
    """``read(u)``: ``(tau, *logged columns)`` of what controller ``name``'s ``step`` returns.

    The built-ins' outputs are read by attribute; a plug-in's step is checked
    and returns that tuple already (:class:`_CheckedPlugin`).
    """
    logged = columns(name)
    if name not in BUILTINS:
        return tuple
    if not logged:
        return lambda u: (u.tau,)
    return operator.attrgetter("tau", *logged)


def build_controller(scenario):
    """A new controller of ``scenario`` (its class, parameters, model, step and set-point).

    Raises
    ------
    ControllerSpecError
        If the controller refuses its settings (a ``ValueError`` at construction).
    """
    name = scenario.controller
    cls = controller_class(name)
    factory = getattr(cls, "from_scenario", None) or cls
    try:
        controller = factory(scenario, scenario.params)
    except ValueError as exc:
        raise ControllerSpecError(f"controller {label(name)}: {exc}") from None
    if name in BUILTINS:
        return controller
    return _CheckedPlugin(controller, label(name), columns(name))


class _CheckedPlugin:
    """A plug-in controller whose outputs are checked: a torque and its logged columns."""

    def __init__(self, controller, name: str, column_names: tuple[str, ...]):
        self._step = controller.step
        self._name = name
        self._columns = column_names
        self._empty = (_NAN,) * len(column_names)

    def step(self, y) -> tuple:
        try:
            u = self._step(y)
        except ControlDivergence:
            raise
        # Whatever a plug-in raises besides divergence is its failure, named as such.
        except Exception as exc:  # noqa: BLE001
            raise ControllerFailure(
                f"controller {self._name} failed at state {tuple(y)}: {type(exc).__name__}: {exc}"
            ) from exc
        try:
            if isinstance(u, (int, float)):
                return (float(u), *self._empty)
            # A logged column the output does not have is logged empty.
            return (float(u.tau), *(float(getattr(u, c, _NAN)) for c in self._columns))
        except (AttributeError, TypeError, ValueError):
            raise ControllerFailure(
                f"controller {self._name} returned {u!r}: expected a "
                f"torque [N.m] or an object with tau"
            ) from None
