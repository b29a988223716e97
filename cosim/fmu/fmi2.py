"""An FMI 2.0 Co-Simulation instance through fmpy (:class:`FmuInstance`)."""

from __future__ import annotations

import ctypes
import itertools
import weakref

from furuta_fmi.variables import CO_SIMULATION

from .common import _STATUS, FmuError, RealPort, _Instance, _text, stderr_log

# fmpy formats an FMI 2.0 message (its printf-style arguments) in a native
# proxy that holds one logger per process, the one registered last: with one
# Python logger per instance, every message went to the newest instance.  So
# every FMI 2.0 instance registers the same dispatcher and gives its FMU its own
# componentEnvironment, by which the dispatcher finds the instance's logger.
_FMI2_LOGGERS: dict = {}  # componentEnvironment -> WeakMethod of _record
_FMI2_ENVIRONMENTS = itertools.count(1)
_FMI2_DISPATCHER = None  # the ctypes callback, made at the first instance


def _fmi2_dispatch(env, instance, status, category, message) -> None:
    record = _FMI2_LOGGERS.get(env)
    target = record() if record is not None else None
    if target is not None:  # else a message of an instance already closed
        target(_text(instance), status, category, message)


class FmuInstance(_Instance):
    """An FMI 2.0 instance of the FMU at ``fmu_path``, Co-Simulation by default.

    Parameters
    ----------
    fmu_path : str or Path
    instance_name : str
    log : callable(instance, status, category, message), optional
        Receives the FMU's log messages; default :func:`stderr_log`.
    required : iterable of str
        Variable names the FMU must have (checked before instantiation).
    interface : str, optional
        ``"co-simulation"`` or ``"model-exchange"`` (for
        :mod:`cosim.plant.model_exchange`, which integrates it; ``do_step`` is
        then not available).
    """

    _FMI = "fmi2"
    _PORT = RealPort

    def __init__(
        self,
        fmu_path,
        instance_name: str,
        log=stderr_log,
        required=(),
        interface: str = CO_SIMULATION,
    ):
        from fmpy.fmi2 import FMU2Model, FMU2Slave

        fmu_path, md, part = self._open_interface(fmu_path, instance_name, log, interface, required)
        self._callbacks = self._make_callbacks()
        cls = FMU2Slave if interface == CO_SIMULATION else FMU2Model
        self._instantiate(
            fmu_path,
            lambda folder: cls(
                guid=md.guid,
                unzipDirectory=folder,
                modelIdentifier=part.modelIdentifier,
                instanceName=instance_name,
            ),
            lambda slave: slave.instantiate(callbacks=self._callbacks, loggingOn=True),
        )
        if interface == CO_SIMULATION:
            self._do_step = self.dll.fmi2DoStep
            self._step_args = (1,)  # noSetFMUStatePriorToCurrentPoint: no rollback

    def _make_callbacks(self):
        """The FMU's callbacks: its messages reach this instance's logger (see _fmi2_dispatch)."""
        global _FMI2_DISPATCHER
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )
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

    def _initialization_calls(self, start_values: dict, start_time: float) -> None:
        """setupExperiment, the Real and Integer start values, initialization mode."""
        reals = {n: v for n, v in start_values.items() if self.types[n] == "Real"}
        integers = {n: v for n, v in start_values.items() if self.types[n] == "Integer"}
        s = self._slave
        s.setupExperiment(startTime=start_time)
        s.enterInitializationMode()
        if reals:
            s.setReal([self.vr[n] for n in reals], [float(v) for v in reals.values()])
        if integers:
            s.setInteger([self.vr[n] for n in integers], [int(v) for v in integers.values()])
        s.exitInitializationMode()
