"""What the FMI 2.0 and 3.0 instances share: errors, the logger, ports, stepping, the caches."""

from __future__ import annotations

import atexit
import ctypes
import functools
import hashlib
import os
import shutil
import sys
import threading
from pathlib import Path

from furuta_fmi.variables import CO_SIMULATION, MODEL_EXCHANGE

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
#: The FMI interfaces by the master's name, as the standard spells them.
INTERFACE_NAMES = {CO_SIMULATION: "Co-Simulation", MODEL_EXCHANGE: "Model Exchange"}

# The model descriptions of the FMUs this process has parsed, by the SHA-256
# of the FMU file.
_DESCRIPTIONS: dict = {}
# The folders this process extracted FMUs into, by the SHA-256 of the FMU file.
_EXTRACTED: dict = {}
_EXTRACTED_LOCK = threading.Lock()


class FmuError(RuntimeError):
    """An FMU failed or refused a call (missing or invalid FMU, bad input)."""


def stderr_log(instance: str, status: str, category: str, message: str) -> None:
    """Default logger: one line per FMU message on stderr."""
    print(f"[{instance}] {status} {category}: {message}", file=sys.stderr)


def _bound_call(function, *args):
    """``function`` (a ctypes function of an FMU) as a call with the fixed C ``args``.

    ``functools.partial`` of a function pointer *without* ``argtypes`` on arguments
    that are ctypes objects already: ctypes converts nothing per call and no Python
    frame runs, which halves the cost of a call through fmpy's prototype (whose
    ``argtypes`` convert every argument at every call).  The arguments are made
    once, of the types of the FMI signature, and kept alive by the partial.
    """
    pointer = ctypes.CFUNCTYPE(ctypes.c_int)(ctypes.cast(function, ctypes.c_void_p).value)
    return functools.partial(pointer, *args)


class RealPort:
    """Fast access to a fixed list of Real variables of one instance.

    ``values`` (optional) is the ctypes double array the port reads into and sets
    from, made here if not given: the system master gives one input port a part of
    another instance's output array (:meth:`values_at`), so that nothing is copied.
    The FMI function calls are bound to their arguments once (:func:`_bound_call`).
    """

    #: The FMI functions of the version (Float64Port: FMI 3.0's).
    _GET, _SET = "fmi2GetReal", "fmi2SetReal"

    def __init__(self, instance, names, values=None):
        self._instance = instance
        self._n = len(names)
        self._vr = (ctypes.c_uint * self._n)(*(instance.vr[n] for n in names))
        if values is not None and len(values) != self._n:
            raise ValueError(f"{len(values)} values for {self._n} variables")
        self._values = (ctypes.c_double * self._n)() if values is None else values
        args = (ctypes.c_void_p(instance.component), *self._size_args())
        self._get = _bound_call(getattr(instance.dll, self._GET), *args)
        self._set = _bound_call(getattr(instance.dll, self._SET), *args)

    def _size_args(self):
        """The arguments after the instance: value references, their number, the values
        (FMI 3.0 adds the number of values)."""
        return (self._vr, ctypes.c_size_t(self._n), self._values)

    @property
    def values(self):
        """The port's ctypes array: what the last ``get`` read, what ``set`` sets."""
        return self._values

    def values_at(self, start: int, n: int):
        """A ctypes array of ``n`` doubles that is ``values[start:start + n]`` (shared memory)."""
        if not 0 <= start <= start + n <= self._n:
            raise ValueError(f"values {start}..{start + n} of {self._n}")
        return (ctypes.c_double * n).from_buffer(
            self._values, start * ctypes.sizeof(ctypes.c_double)
        )

    def raw_get(self):
        """``(call, instance, what)``: ``call()`` is the FMU's get function into
        :attr:`values`, its C arguments bound (no Python frame), returning the status."""
        return self._get, self._instance, self._GET

    def raw_set(self):
        """``(call, instance, what)``: ``call()`` sets the variables to :attr:`values`."""
        return self._set, self._instance, self._SET

    # get and set run at every communication step: the status test is inline
    # and check() is called only to raise.

    def get(self) -> tuple:
        """The current values."""
        status = self._get()
        if status > 1:
            self._instance.check(self._GET, status)
        return tuple(self._values[:])  # a slice is a list made in C: faster than tuple(array)

    def set(self, values) -> None:
        """Set the values (as many as names)."""
        self._values[:] = values
        status = self._set()
        if status > 1:
            self._instance.check(self._SET, status)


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
        fmu_path = _existing(fmu_path)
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

    def _open_interface(self, fmu_path, instance_name: str, log, interface: str, required):
        """:meth:`_open`, then the model description's part of ``interface``
        (``"co-simulation"`` or ``"model-exchange"``) and the required names checked;
        return the path, the model description and that part."""
        if interface not in INTERFACE_NAMES:
            raise ValueError(f"unknown interface {interface!r}")
        self.interface = interface
        fmu_path, md = self._open(fmu_path, instance_name, log)
        part = md.coSimulation if interface == CO_SIMULATION else md.modelExchange
        if part is None:
            raise FmuError(f"{fmu_path} has no {INTERFACE_NAMES[interface]} interface")
        self._check_required(fmu_path, required)
        return fmu_path, md, part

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

    def port(self, names, values=None):
        """A :class:`RealPort` (FMI 2.0) or :class:`Float64Port` (FMI 3.0) on ``names``
        (``values``: the ctypes array it uses, see :class:`RealPort`)."""
        self._check_names(names)
        return self._PORT(self, list(names), values)

    @property
    def slave(self):
        """fmpy's FMU2Slave, FMU3Slave or FMU3Model, for calls this class does not wrap."""
        return self._slave

    def initialize(self, start_values: dict, start_time: float = 0.0) -> None:
        """Set start values (by name), enter and exit initialization mode.

        Raises
        ------
        FmuError
            If a call fails or the FMU logs a refusal at status error.
        """
        from fmpy.fmi1 import FMICallException

        self._check_names(start_values)
        self.last_status = ""
        try:
            self._initialization_calls(start_values, start_time)
            self._initialized = True
        except FMICallException as exc:
            if self.last_status in ("error", "fatal"):  # the FMU's own words, once
                raise FmuError(f"{self.name}: {self.last_message}") from exc
            raise FmuError(f"{self.name}: {exc}{self._refusal_detail()}") from exc
        if self.last_status in ("error", "fatal"):
            raise FmuError(f"{self.name}: {self.last_message}")

    #: Whether a refusal may come with status OK, logged at error only (FMI 3.0:
    #: pythonfmu3), so that a caller of the raw functions must look at the log too.
    refuses_by_log = False

    def raw_do_step(self, h: float):
        """``(call, start, self)``: ``call()`` is the FMU's doStep from ``start.value``
        (a ctypes double the caller sets before each call) over ``h``, its C arguments
        bound (:func:`_bound_call`), returning the status; a status other than OK goes
        to :meth:`step_done`, after ``last_status`` is cleared before the call, as
        :meth:`do_step` does."""
        start = ctypes.c_double(0.0)
        args = [ctypes.c_void_p(self.component), start, ctypes.c_double(h)]
        # The flags after the step size: a Python int (FMI 2.0) in its C type, the
        # ctypes objects and references of FMI 3.0 as they are.
        for arg, kind in zip(self._step_args, self._do_step.argtypes[3:]):
            args.append(kind(arg) if isinstance(arg, int) else arg)
        return _bound_call(self._do_step, *args), start, self

    def do_step(self, t: float, h: float) -> bool:
        """doStep(t, h): True when done, False when discarded (not a refusal)."""
        self.last_status = ""
        status = self._do_step(self.component, t, h, *self._step_args)
        return status == 0 or self.step_done(status)

    def step_done(self, status: int) -> bool:
        """What doStep's ``status`` means: True when done, False when discarded (not
        a refusal); FmuError for a refusal or a failure."""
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


def fmi_version(fmu_path) -> str:
    """The ``fmiVersion`` of the FMU at ``fmu_path`` ("2.0", "3.0", ...).

    Raises
    ------
    FmuError
        If the file is missing or is no FMU.
    """
    return model_description(fmu_path).fmiVersion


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


def model_description(fmu_path):
    """fmpy's model description of the FMU at ``fmu_path`` (parsed once per content).

    Raises
    ------
    FmuError
        If the file is missing or is no FMU.
    """
    fmu_path = _existing(fmu_path)
    return _model_description(fmu_path, _digest(fmu_path))


def _existing(fmu_path) -> Path:
    """``fmu_path`` as a Path; FmuError if it is not a file."""
    fmu_path = Path(fmu_path)
    if not fmu_path.is_file():
        raise FmuError(f"FMU not found: {fmu_path}")
    return fmu_path
