"""What the FMI 2.0 and 3.0 adapters share, whatever the exporter: the lifecycle of a slave.

:class:`SlaveCore` is a mixin of both adapters (:class:`furuta_fmi.fmi2.TableSlave`,
:class:`furuta_fmi.fmi3.TableSlave3`).  It applies the rules every model
obeys and calls the model's hooks, the contract between the framework and a
model folder (``furuta_fmus.<Model>.model``): :class:`CoSimulationHooks` (and,
for an adapter that offers Model Exchange, :class:`ModelExchangeHooks`) are the
hooks a model must give, checked when a slave class is made
(:func:`missing_hooks`: a class that lacks one is a :class:`HookError`, so the
build fails instead of the FMU answering fmi2Fatal); :class:`SlaveCore` gives
defaults for the others (``start_model``, ``model_state``,
``restore_model_state``, ``variable_getter``, ``variable_setter``).

* exitInitializationMode builds the model; a refusal is a message at status
  error, and every later step is refused with it (:attr:`Lifecycle.REFUSED`);
* doStep is refused outside :attr:`Lifecycle.STEPPING` and whenever the model
  says why (``step_problem``); a step the model discards is a message at
  status discard, the state kept;
* an initial-value parameter (``theta1_0``) also sets its output until
  initialization ends;
* an FMU state holds the lifecycle, the refusal and the model's own part; a
  restored state of a stepping slave builds the model again from it.

An adapter provides ``log_error(message)``, ``log_discard(message)`` and
``log_warning(message)``.
Standard library only (embedded in the FMUs).
"""

from __future__ import annotations

from typing import Protocol

from .lifecycle import NOT_INITIALIZED, TERMINATED, Lifecycle

_LIFECYCLE, _REFUSAL, _MODEL = "_lifecycle", "_refusal", "_model"


class CoSimulationHooks(Protocol):
    """The hooks every model gives (no default): what initialization and a step do.

    The model reads and writes its variables as attributes named as in its
    table.  No hook raises: pythonfmu and pythonfmu3 answer a Python
    exception with a fatal status and release the slave's objects twice
    (:mod:`furuta_fmi.fmi2`); a refusal is a message.
    """

    def build_model(self) -> str:
        """Build the model from the variables (parameters, initial values): the reason it
        refuses, or "".  At exitInitializationMode, and again when an FMU state of a
        stepping slave is restored."""

    def step_problem(self, current_time: float, step_size: float) -> str:
        """Why this doStep cannot be taken ("" if it can); the model checks the time
        (:func:`furuta_fmi.lifecycle.time_problem` against ``own_time``)."""

    def advance_model(self, current_time: float, step_size: float) -> str:
        """Take the step; a message if it is discarded (the state is then kept)."""


class ModelExchangeHooks(CoSimulationHooks, Protocol):
    """The hooks of a model whose adapter also offers Model Exchange (FMI 3.0)."""

    def derivative_problem(self, before_initialization: bool) -> tuple:
        """Why the derivatives cannot be computed now ("" if they can), and the
        parameters to compute them with (in initialization mode: those set so far)."""

    def derivatives(self, params) -> list:
        """The continuous states' derivatives (table order) for ``params``."""


class HookError(TypeError):
    """A slave class lacks a hook its adapter calls (:class:`CoSimulationHooks`)."""


def contract_hooks(contract) -> tuple[str, ...]:
    """The hook names of ``contract`` (a hooks Protocol and its bases), in declaration order."""
    names = []
    for klass in reversed(contract.__mro__):
        if CoSimulationHooks in klass.__mro__:
            names += [
                n
                for n, v in vars(klass).items()
                if callable(v) and not n.startswith("_") and n not in names
            ]
    return tuple(names)


def missing_hooks(cls, contract) -> list[str]:
    """The hooks of ``contract`` that the class ``cls`` does not give."""
    return [name for name in contract_hooks(contract) if not callable(getattr(cls, name, None))]


class SlaveCore:
    """The lifecycle, the step rules and the FMU state of a table-made slave.

    An adapter derives from it and names the hooks it calls in its own
    ``HOOKS``; every class made from an adapter (a model's slave) is checked
    against them when it is made.
    """

    TABLE = None
    lifecycle = Lifecycle.INSTANTIATED
    #: Why the slave refuses to step in state REFUSED ("" otherwise).
    refusal = ""
    #: The hooks the adapter calls (each adapter sets its own).
    HOOKS = CoSimulationHooks

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "HOOKS" in vars(cls):  # an adapter: the classes made from it are checked
            return
        missing = missing_hooks(cls, cls.HOOKS)
        if missing:
            raise HookError(
                f"{cls.__name__}: the model lacks the hook"
                f"{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
                f"(furuta_fmi.slave.{cls.HOOKS.__name__})"
            )

    # -- hooks of the model with a default --------------------------------------

    def variable_getter(self, name: str):
        """A getter of a variable that is computed or has side effects (None: the
        attribute of that name)."""
        return None

    def variable_setter(self, name: str):
        """A setter of a variable that has side effects (None: the attribute)."""
        return None

    def start_model(self) -> None:
        """At exitInitializationMode, after ``build_model``: set the initial state."""

    def model_state(self) -> dict:
        """The model's own part of an FMU state (JSON values), beyond the variables."""
        return {}

    def restore_model_state(self, state: dict) -> None:
        """Restore what :meth:`model_state` gave."""

    # -- the rules -------------------------------------------------------------

    def start_value(self, name: str):
        """The value a variable holds when the slave is made
        (:meth:`furuta_fmi.variables.VariableTable.start_value`)."""
        return self.TABLE.start_value(name)

    def initial_value_setter(self, name: str, state: str, setter=None):
        """Setter of the initial-value parameter ``name`` that, before initialization
        ends, also sets the output ``state`` (then its initial value).  Later (a set of a
        fixed parameter then is refused by the adapters) it changes neither."""

        def set_initial_value(value):
            if setter is None:
                setattr(self, name, value)
            else:
                setter(value)
            if self.lifecycle.before_initialization:
                setattr(self, state, value)

        return set_initial_value

    def _build(self, refused: str) -> bool:
        """Build the model; on a refusal enter REFUSED with ``refused: <why>`` and log it."""
        problem = self.build_model()
        if problem:
            self.lifecycle = Lifecycle.REFUSED
            self.refusal = f"{refused}: {problem}"
            self.log_error(self.refusal)
            return False
        return True

    def exit_initialization_mode(self):
        if self.lifecycle is not Lifecycle.INSTANTIATED:
            # FMI: only in initialization mode (a second call, after a refusal, ...).
            self.log_error(
                f"exitInitializationMode refused: the FMU is "
                f"{self.lifecycle.value}, not in initialization mode"
            )
            return
        if self._build("initialization refused"):
            self.lifecycle = Lifecycle.STEPPING
            self.refusal = ""
            self.start_model()

    def terminate(self):
        """No step after terminate (FMI); outputs can still be read."""
        self.lifecycle = Lifecycle.TERMINATED
        self.refusal = TERMINATED
        return super().terminate()

    def step_refusal(self) -> str:
        """Why the lifecycle forbids a step ("" in STEPPING)."""
        if self.lifecycle is Lifecycle.STEPPING:
            return ""
        return self.refusal or NOT_INITIALIZED

    def take_step(self, current_time: float, step_size: float) -> bool:
        """doStep's rules and the model's step; False (and a message) when not taken."""
        problem = self.step_refusal() or self.step_problem(current_time, step_size)
        if problem:
            self.log_error(f"doStep refused: {problem}")
            return False
        discarded = self.advance_model(current_time, step_size)
        if discarded:
            self.log_discard(discarded)
            return False
        return True

    # -- FMU state ---------------------------------------------------------------

    def core_state(self) -> dict:
        """The lifecycle's part of an FMU state (JSON values)."""
        return {_LIFECYCLE: self.lifecycle.name, _REFUSAL: self.refusal, _MODEL: self.model_state()}

    def restore_core_state(self, state: dict) -> dict:
        """Take the lifecycle's part out of ``state`` (a copy); return the rest."""
        state = dict(state)
        self.lifecycle = Lifecycle[state.pop(_LIFECYCLE, self.lifecycle.name)]
        self.refusal = state.pop(_REFUSAL, self.refusal)
        self._restored_model = state.pop(_MODEL, {})
        return state

    def finish_restore(self) -> None:
        """After the variables are restored: build the model again if it steps."""
        if self.lifecycle is Lifecycle.STEPPING and not self._build(
            "restored state has invalid parameters"
        ):
            return
        self.restore_model_state(self._restored_model)


__all__ = [
    "CoSimulationHooks",
    "HookError",
    "ModelExchangeHooks",
    "SlaveCore",
    "contract_hooks",
    "missing_hooks",
]
