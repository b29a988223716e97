"""One FMI 2.0 or 3.0 instance through fmpy, for the project's masters.

:class:`FmuInstance` extracts an FMU, instantiates it with a logger that
forwards the FMU's messages, and offers what a fixed-step master needs:
start values and initialization, fast real-valued ports (preallocated ctypes
arrays and the raw FMI functions: a communication step costs a few C calls),
``doStep``, ``fmi2Reset`` and a ``close`` that always frees the instance.

An FMU is read and extracted once per process, whatever number of instances
are made of it (by content: a rebuilt FMU at the same path is a new entry):
the instances share the model description and one extracted folder, which
:func:`release_extracted` deletes (called at exit, and by long-lived processes
such as sweep workers when they free their instances).

The project's FMUs never raise inside their slaves; they refuse a call by a
message at status ``error`` (and fmi2Discard from doStep).  This class turns
such a refusal into :class:`FmuError`, so a discard returned to the caller
means only that the step could not be computed (a numerical divergence).

:class:`Fmu3Instance` does the same for FMI 3.0 (Co-Simulation, or Model
Exchange for :mod:`cosim.model_exchange`); :func:`open_instance` picks the
class from the ``fmiVersion`` the FMU declares.
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import itertools
import os
import shutil
import threading
import sys
import weakref
from pathlib import Path

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")

# The model descriptions of the FMUs this process has parsed, by the SHA-256
# of the FMU file.
_DESCRIPTIONS: dict = {}
# The folders this process extracted FMUs into, by the SHA-256 of the FMU file.
_EXTRACTED: dict = {}
_EXTRACTED_LOCK = threading.Lock()

# fmpy formats an FMI 2.0 message (its printf-style arguments) in a native
# proxy that holds one logger per process, the one registered last: with one
# Python logger per instance, every message went to the newest instance.  So
# every FMI 2.0 instance registers the same dispatcher and gives its FMU its own
# componentEnvironment, by which the dispatcher finds the instance's logger.
_FMI2_LOGGERS: dict = {}            # componentEnvironment -> WeakMethod of _record
_FMI2_ENVIRONMENTS = itertools.count(1)
_FMI2_DISPATCHER = None             # the ctypes callback, made at the first instance


def _fmi2_dispatch(env, instance, status, category, message) -> None:
    record = _FMI2_LOGGERS.get(env)
    target = record() if record is not None else None
    if target is not None:          # else a message of an instance already closed
        target(_text(instance), status, category, message)


class FmuError(RuntimeError):
    """An FMU failed or refused a call (missing or invalid FMU, bad input)."""


def stderr_log(instance: str, status: str, category: str, message: str) -> None:
    """Default logger: one line per FMU message on stderr."""
    print(f"[{instance}] {status} {category}: {message}", file=sys.stderr)


class RealPort:
    """Fast access to a fixed list of Real variables of one instance."""

    #: The FMI functions of the version (Float64Port: FMI 3.0's).
    _GET, _SET = "fmi2GetReal", "fmi2SetReal"

    def __init__(self, instance, names):
        self._instance = instance
        self._component = instance.component
        self._n = len(names)
        self._vr = (ctypes.c_uint * self._n)(*(instance.vr[n] for n in names))
        self._values = (ctypes.c_double * self._n)()
        self._get = getattr(instance.dll, self._GET)
        self._set = getattr(instance.dll, self._SET)

    # get and set run at every communication step: the status test is inline
    # and check() is called only to raise.

    def get(self) -> tuple:
        """The current values."""
        status = self._get(self._component, self._vr, self._n, self._values)
        if status > 1:
            self._instance.check("fmi2GetReal", status)
        return tuple(self._values[:])  # a slice is a list made in C: faster than tuple(array)

    def set(self, values) -> None:
        """Set the values (as many as names)."""
        self._values[:] = values
        status = self._set(self._component, self._vr, self._n, self._values)
        if status > 1:
            self._instance.check("fmi2SetReal", status)


class _Instance:
    """What the FMI 2.0 and 3.0 instances share: stepping, reset, close.

    A subclass sets ``_FMI`` (the prefix of the FMI functions), ``dll``,
    ``component``, ``_do_step`` and ``_step_args`` (doStep's arguments after
    the step size), and provides ``check``.
    """

    _FMI = ""
    #: The port class of the version (RealPort or Float64Port), set below.
    _PORT = None

    def _open(self, fmu_path, instance_name: str, log):
        """Check the file and read its model description; return the path and it."""
        fmu_path = Path(fmu_path)
        if not fmu_path.is_file():
            raise FmuError(f"FMU not found: {fmu_path} (build it with 'make fmu')")
        self.name = instance_name
        self._initialized = False
        self._log = log
        self.last_message = ""
        self.last_status = ""
        self._slave = None
        self._digest = _digest(fmu_path)
        md = _model_description(fmu_path, self._digest)
        self.model_description = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        return fmu_path, md

    def _check_required(self, fmu_path: Path, required) -> None:
        missing = [n for n in required if n not in self.vr]
        if missing:
            raise FmuError(f"{fmu_path} lacks the variables {', '.join(missing)}")

    def _instantiate(self, fmu_path: Path, make_slave, instantiate) -> None:
        """Extract the FMU (once per process), make fmpy's object and instantiate it.

        On any error the instance is closed before the error propagates.
        """
        try:
            self._unzip_dir = _extracted(fmu_path, self._digest)
            self._slave = make_slave(self._unzip_dir)
            instantiate(self._slave)
        except Exception:
            self.close()
            raise
        self.dll = self._slave.dll
        self.component = self._slave.component

    def _check_names(self, names) -> None:
        unknown = [n for n in names if n not in self.vr]
        if unknown:
            raise FmuError(f"{self.name} has no variables {', '.join(unknown)}")

    def _record(self, instance: str, status: int, category, message) -> None:
        """Remember one message of the FMU (for refusals) and forward it to the log.

        ``category`` and ``message`` are the C strings of the logger callback
        (bytes or None); invalid UTF-8 is replaced, never raised on: the
        callback runs inside the FMU's call.
        """
        text = _text(message)
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        self.last_message, self.last_status = text, label
        self._log(instance, label, _text(category), text)

    def _refusal_detail(self) -> str:
        return f": {self.last_message}" if self.last_message else ""

    def port(self, names):
        """A :class:`RealPort` (FMI 2.0) or :class:`Float64Port` (FMI 3.0) on ``names``."""
        self._check_names(names)
        return self._PORT(self, list(names))

    @property
    def slave(self):
        """fmpy's FMU2Slave, FMU3Slave or FMU3Model, for calls this class does not wrap."""
        return self._slave

    def do_step(self, t: float, h: float) -> bool:
        """doStep(t, h): True when done, False when discarded (not a refusal)."""
        self.last_status = ""
        status = self._do_step(self.component, t, h, *self._step_args)
        if status == 0:
            return True
        if status == 2 and self.last_status not in ("error", "fatal"):
            return False
        if status == 2:
            self.last_status = ""  # reported now, not again by the next call
            raise FmuError(f"{self.name}: {self.last_message}")
        self.check(f"{self._FMI}DoStep", status)
        return True

    def reset(self) -> None:
        """Reset: the instance is as after instantiation, ready for ``initialize``."""
        self.last_message = ""
        self.last_status = ""
        self.check(f"{self._FMI}Reset", getattr(self.dll, f"{self._FMI}Reset")(self.component))
        self._initialized = False

    def close(self) -> None:
        """Terminate and free the instance (idempotent)."""
        slave, self._slave = self._slave, None
        # No component: instantiation failed or the instance is freed already.
        if getattr(slave, "component", None) is not None:
            if self._initialized:  # Terminate is allowed after initialization only
                try:
                    slave.terminate()
                except Exception:  # an instance in error state may refuse
                    pass
            slave.freeInstance()
        # The extracted folder is shared by the instances: release_extracted deletes it.

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class FmuInstance(_Instance):
    """An FMI 2.0 CS instance of the FMU at ``fmu_path``.

    Parameters
    ----------
    fmu_path : str or Path
    instance_name : str
    log : callable(instance, status, category, message), optional
        Receives the FMU's log messages; default :func:`stderr_log`.
    required : iterable of str
        Variable names the FMU must have (checked before instantiation).
    """

    _FMI = "fmi2"
    _PORT = RealPort

    def __init__(self, fmu_path, instance_name: str, log=stderr_log, required=()):
        from fmpy.fmi2 import FMU2Slave

        fmu_path, md = self._open(fmu_path, instance_name, log)
        if md.coSimulation is None:
            raise FmuError(f"{fmu_path} has no Co-Simulation interface")
        self._check_required(fmu_path, required)
        self._callbacks = self._make_callbacks()
        self._instantiate(
            fmu_path,
            lambda folder: FMU2Slave(guid=md.guid, unzipDirectory=folder,
                                     modelIdentifier=md.coSimulation.modelIdentifier,
                                     instanceName=instance_name),
            lambda slave: slave.instantiate(callbacks=self._callbacks, loggingOn=True))
        self._do_step = self.dll.fmi2DoStep
        self._step_args = (1,)  # noSetFMUStatePriorToCurrentPoint: no rollback

    def _make_callbacks(self):
        """The FMU's callbacks: its messages reach this instance's logger (see _fmi2_dispatch)."""
        global _FMI2_DISPATCHER
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        if _FMI2_DISPATCHER is None:
            _FMI2_DISPATCHER = fmi2CallbackLoggerTYPE(_fmi2_dispatch)
        self._environment = next(_FMI2_ENVIRONMENTS)
        _FMI2_LOGGERS[self._environment] = weakref.WeakMethod(self._record)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _FMI2_DISPATCHER
        callbacks.componentEnvironment = self._environment
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # Registered again at every instantiation: fmpy's own calls (simulate_fmu)
        # register theirs.
        addLoggerProxy(ctypes.byref(callbacks))
        return callbacks

    def close(self) -> None:
        """Terminate and free the instance (idempotent)."""
        try:
            super().close()
        finally:
            _FMI2_LOGGERS.pop(self._environment, None)

    def check(self, what: str, status: int) -> None:
        """Raise FmuError for an FMI status above warning."""
        if status > 1:
            label = _STATUS[status] if status < len(_STATUS) else str(status)
            raise FmuError(f"{self.name}: {what} returned {label}{self._refusal_detail()}")

    def initialize(self, start_values: dict, start_time: float = 0.0) -> None:
        """Set start values (Real or Integer, by name), enter and exit initialization mode.

        Raises
        ------
        FmuError
            If a call fails or the FMU logs a refusal at status error.
        """
        from fmpy.fmi1 import FMICallException

        self._check_names(start_values)
        reals = {n: v for n, v in start_values.items() if self.types[n] == "Real"}
        integers = {n: v for n, v in start_values.items() if self.types[n] == "Integer"}
        s = self._slave
        self.last_status = ""
        try:
            s.setupExperiment(startTime=start_time)
            s.enterInitializationMode()
            if reals:
                s.setReal([self.vr[n] for n in reals], [float(v) for v in reals.values()])
            if integers:
                s.setInteger([self.vr[n] for n in integers], [int(v) for v in integers.values()])
            s.exitInitializationMode()
            self._initialized = True
        except FMICallException as exc:
            raise FmuError(f"{self.name}: {exc}{self._refusal_detail()}") from exc
        if self.last_status in ("error", "fatal"):
            raise FmuError(f"{self.name}: {self.last_message}")


# -- FMI 3.0 -----------------------------------------------------------------


def fmi_version(fmu_path) -> str:
    """The ``fmiVersion`` of the FMU at ``fmu_path`` ("2.0", "3.0", ...).

    Raises
    ------
    FmuError
        If the file is missing or is no FMU.
    """
    fmu_path = Path(fmu_path)
    if not fmu_path.is_file():
        raise FmuError(f"FMU not found: {fmu_path} (build it with 'make fmu')")
    return _model_description(fmu_path, _digest(fmu_path)).fmiVersion


def open_instance(fmu_path, instance_name: str, log=stderr_log, required=()):
    """A Co-Simulation instance of the FMU at ``fmu_path``, for the FMI version it declares.

    :class:`FmuInstance` for FMI 2.0, :class:`Fmu3Instance` for FMI 3.0; both
    offer the same methods.
    """
    version = fmi_version(fmu_path)
    if version == "2.0":
        return FmuInstance(fmu_path, instance_name, log, required)
    if version.startswith("3."):
        return Fmu3Instance(fmu_path, instance_name, log, required)
    raise FmuError(f"{fmu_path}: FMI version {version} is not supported (2.0 or 3.0)")


class Float64Port(RealPort):
    """Fast access to a fixed list of Float64 variables of one FMI 3.0 instance."""

    _GET, _SET = "fmi3GetFloat64", "fmi3SetFloat64"

    def get(self) -> tuple:
        """The current values."""
        n = self._n
        self._instance.check("fmi3GetFloat64",
                             self._get(self._component, self._vr, n, self._values, n))
        return tuple(self._values)

    def set(self, values) -> None:
        """Set the values (as many as names)."""
        self._values[:] = values
        n = self._n
        self._instance.check("fmi3SetFloat64",
                             self._set(self._component, self._vr, n, self._values, n))


class Fmu3Instance(_Instance):
    """An FMI 3.0 instance through fmpy, Co-Simulation by default.

    The same methods as :class:`FmuInstance`; ``interface="model-exchange"``
    instantiates the Model Exchange interface instead (for
    :mod:`cosim.model_exchange`, which integrates it), where ``do_step`` is
    not available.  A refusal logged at status error by the FMU becomes
    :class:`FmuError`, also from calls whose status pythonfmu3 leaves at OK
    (it has no way to return another from Python).
    """

    _FMI = "fmi3"
    _PORT = Float64Port

    def __init__(self, fmu_path, instance_name: str, log=stderr_log, required=(),
                 interface: str = "co-simulation"):
        from fmpy.fmi3 import FMU3Model, FMU3Slave

        if interface not in ("co-simulation", "model-exchange"):
            raise ValueError(f"unknown interface {interface!r}")
        self.interface = interface
        fmu_path, md = self._open(fmu_path, instance_name, log)
        part = md.coSimulation if interface == "co-simulation" else md.modelExchange
        if part is None:
            raise FmuError(f"{fmu_path} has no {interface.replace('-', ' ').title()} interface")
        self._check_required(fmu_path, required)
        cls = FMU3Slave if interface == "co-simulation" else FMU3Model
        self._logger = self._make_logger()
        self._instantiate(
            fmu_path,
            lambda folder: cls(guid=md.guid, unzipDirectory=folder,
                               modelIdentifier=part.modelIdentifier, instanceName=instance_name),
            lambda slave: slave.instantiate(loggingOn=True, logMessage=self._logger))
        if interface == "co-simulation":
            from fmpy.fmi3 import fmi3Boolean, fmi3Float64

            self._step_flags = [fmi3Boolean() for _ in range(3)]
            self._step_end = fmi3Float64()
            self._step_args = (fmi3Boolean(True), *map(ctypes.byref, self._step_flags),
                               ctypes.byref(self._step_end))
            self._do_step = self.dll.fmi3DoStep

    def _make_logger(self):
        def logger(_env, status, category, message):
            self._record(self.name, status, category, message)
        return logger

    def check(self, what: str, status: int) -> None:
        """Raise FmuError for an FMI status above warning or a refusal logged at error."""
        if status > 1 or self.last_status in ("error", "fatal"):
            label = _STATUS[status] if status < len(_STATUS) else str(status)
            self.last_status = ""
            raise FmuError(f"{self.name}: {what} returned {label}{self._refusal_detail()}")

    def initialize(self, start_values: dict, start_time: float = 0.0) -> None:
        """Set Float64 start values (by name), enter and exit initialization mode.

        Raises
        ------
        FmuError
            If a call fails or the FMU logs a refusal at status error.
        """
        from fmpy.fmi1 import FMICallException

        self._check_names(start_values)
        other = [n for n in start_values if self.types[n] != "Float64"]
        if other:
            raise FmuError(f"{self.name}: {', '.join(other)} are not Float64 variables")
        s = self._slave
        self.last_status = ""
        try:
            s.enterInitializationMode(startTime=start_time)
            if start_values:
                s.setFloat64([self.vr[n] for n in start_values],
                             [float(v) for v in start_values.values()])
            s.exitInitializationMode()
            self._initialized = True
        except FMICallException as exc:
            raise FmuError(f"{self.name}: {exc}{self._refusal_detail()}") from exc
        if self.last_status in ("error", "fatal"):
            raise FmuError(f"{self.name}: {self.last_message}")


def _text(c_string) -> str:
    """A C string of a logger callback as text ("" for NULL)."""
    return c_string.decode("utf-8", "replace") if c_string else ""


def _digest(fmu_path: Path) -> str:
    try:
        return hashlib.sha256(fmu_path.read_bytes()).hexdigest()
    except OSError as exc:
        raise FmuError(f"cannot read {fmu_path}: {exc.strerror or exc}") from exc


def _extracted(fmu_path: Path, digest: str) -> str:
    """The folder into which this process extracted the FMU file of content ``digest``."""
    from fmpy import extract

    with _EXTRACTED_LOCK:
        folder = _EXTRACTED.get(digest)
        if folder is None or not os.path.isdir(folder):
            if not _EXTRACTED:
                atexit.register(release_extracted)
            folder = _EXTRACTED[digest] = extract(str(fmu_path))
    return folder


def release_extracted() -> None:
    """Delete the folders this process extracted FMUs into (instances must be freed)."""
    with _EXTRACTED_LOCK:
        folders = list(_EXTRACTED.values())
        _EXTRACTED.clear()
    for folder in folders:
        shutil.rmtree(folder, ignore_errors=True)


def _model_description(fmu_path: Path, digest: str):
    """The model description of the FMU file of content ``digest``, parsed once."""
    from fmpy import read_model_description

    md = _DESCRIPTIONS.get(digest)
    if md is None:
        try:
            md = read_model_description(str(fmu_path), validate=False)
        except Exception as exc:  # fmpy raises bare Exception for a bad archive
            raise FmuError(f"cannot read {fmu_path}: {exc}") from exc
        _DESCRIPTIONS[digest] = md
    return md
