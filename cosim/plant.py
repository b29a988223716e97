"""Plant drivers of the master: the FMU through fmpy, or the same slave in-process.

Both drivers offer one small interface, used by :mod:`cosim.loop`:

``initialize(params, x0, start_time)``
    set parameters and initial state, enter and exit initialization mode;
``outputs()``
    the outputs (theta1, theta2, omega1, omega2) now;
``do_step(t, h, tau)``
    set the input ``tau`` [N.m] and advance from ``t`` by ``h`` [s]; returns
    False when the plant discards the step because its state would become
    non-finite (the state is then unchanged);
``reset()``
    back to the state right after instantiation (``fmi2Reset``), so that one
    instance serves many runs;
``close()``
    release everything (also on errors; the drivers are context managers).

This is the only module of the project that imports fmpy.
"""

from __future__ import annotations

import ctypes
import shutil
import sys
from pathlib import Path

from furuta_model import PendulumParameters, PendulumState, parameter_names

#: Output variables of the plant FMU, in state-vector order.
OUTPUT_NAMES = PendulumState._fields
#: Initial-state parameters of the plant FMU, in state-vector order.
INITIAL_STATE_NAMES = tuple(f"{n}_0" for n in PendulumState._fields)

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


class PlantError(RuntimeError):
    """The plant failed or refused a call (missing or invalid FMU, bad input).

    The plant FMU never raises inside its slave (see furuta_pendulum_slave):
    it refuses a call by logging a message at status ``error`` and, in
    doStep, by returning fmi2Discard.  The drivers turn such a refusal into
    this exception, so that a discard means only a numerical divergence.
    """


def _stderr_log(instance: str, status: str, category: str, message: str) -> None:
    print(f"[{instance}] {status} {category}: {message}", file=sys.stderr)


class FmuPlant:
    """The plant FMU, instantiated with fmpy's ``FMU2Slave``.

    Parameters
    ----------
    fmu_path : str or Path
        Path of ``FurutaPendulum.fmu``.
    instance_name : str
    log : callable(instance, status, category, message), optional
        Receives the FMU's log messages; default: print them on stderr.
    """

    def __init__(self, fmu_path, instance_name: str = "plant", log=_stderr_log):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        fmu_path = Path(fmu_path)
        if not fmu_path.is_file():
            raise PlantError(f"FMU not found: {fmu_path} (build it with 'make fmu')")
        self._log = log
        self._last_message = ""
        self._last_status = ""
        self._unzip_dir = None
        self._slave = None
        try:
            md = read_model_description(str(fmu_path), validate=False)
        except Exception as exc:  # fmpy raises bare Exception for a bad archive
            raise PlantError(f"cannot read {fmu_path}: {exc}") from exc
        if md.coSimulation is None:
            raise PlantError(f"{fmu_path} has no Co-Simulation interface")
        self.model_description = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        missing = [n for n in (*parameter_names(), *INITIAL_STATE_NAMES, "tau", *OUTPUT_NAMES)
                   if n not in self.vr]
        if missing:
            raise PlantError(f"{fmu_path} lacks the variables {', '.join(missing)}")
        try:
            self._unzip_dir = extract(str(fmu_path))
            self._slave = FMU2Slave(guid=md.guid, unzipDirectory=self._unzip_dir,
                                    modelIdentifier=md.coSimulation.modelIdentifier,
                                    instanceName=instance_name)
            self._callbacks = self._make_callbacks()
            self._slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception:
            self.close()
            raise
        # Hot path: preallocated ctypes arrays and the raw FMI functions, so a
        # communication step costs three C calls and no list building.
        dll = self._slave.dll
        self._component = self._slave.component
        self._get_real = dll.fmi2GetReal
        self._set_real = dll.fmi2SetReal
        self._do_step = dll.fmi2DoStep
        n = len(OUTPUT_NAMES)
        self._out_vr = (ctypes.c_uint * n)(*(self.vr[k] for k in OUTPUT_NAMES))
        self._out_val = (ctypes.c_double * n)()
        self._tau_vr = (ctypes.c_uint * 1)(self.vr["tau"])
        self._tau_val = (ctypes.c_double * 1)()
        self._n_out = n

    def _make_callbacks(self):
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        def logger(_env, instance, status, category, message):
            text = message.decode("utf-8", "replace") if message else ""
            label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
            self._last_message, self._last_status = text, label
            self._log(instance.decode("utf-8", "replace") if instance else "", label,
                      category.decode("utf-8", "replace") if category else "", text)

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(callbacks))
        return callbacks

    def _check(self, what: str, status: int) -> None:
        if status > 1:
            detail = f": {self._last_message}" if self._last_message else ""
            raise PlantError(f"{what} returned {_STATUS[status] if status < 6 else status}{detail}")

    def initialize(self, params: PendulumParameters, x0: PendulumState,
                   start_time: float = 0.0) -> None:
        """Set parameters and initial state and leave initialization mode."""
        from fmpy.fmi1 import FMICallException

        names = (*parameter_names(), *INITIAL_STATE_NAMES)
        values = (*(getattr(params, n) for n in parameter_names()), *x0)
        s = self._slave
        self._last_status = ""
        try:
            s.setupExperiment(startTime=start_time)
            s.enterInitializationMode()
            s.setReal([self.vr[n] for n in names], list(values))
            s.exitInitializationMode()
        except FMICallException as exc:
            detail = f": {self._last_message}" if self._last_message else ""
            raise PlantError(f"{exc}{detail}") from exc
        if self._last_status in ("error", "fatal"):
            raise PlantError(self._last_message)

    def outputs(self) -> tuple[float, float, float, float]:
        self._check("fmi2GetReal", self._get_real(self._component, self._out_vr,
                                                  self._n_out, self._out_val))
        return tuple(self._out_val)

    def do_step(self, t: float, h: float, tau: float) -> bool:
        self._tau_val[0] = tau
        self._check("fmi2SetReal", self._set_real(self._component, self._tau_vr, 1,
                                                  self._tau_val))
        self._last_status = ""
        status = self._do_step(self._component, t, h, 1)
        if status == 0:
            return True
        if status == 2 and self._last_status not in ("error", "fatal"):
            return False
        if status == 2:
            raise PlantError(self._last_message)
        self._check("fmi2DoStep", status)
        return True

    def reset(self) -> None:
        """fmi2Reset: the instance is as after instantiation, ready for ``initialize``."""
        self._last_message = ""
        self._check("fmi2Reset", self._slave.dll.fmi2Reset(self._component))

    def close(self) -> None:
        """Terminate and free the instance and delete the extracted FMU."""
        slave, self._slave = self._slave, None
        if slave is not None:
            try:
                if getattr(slave, "component", None) is not None:
                    try:
                        slave.terminate()
                    except Exception:  # an instance in error state may refuse
                        pass
                    slave.freeInstance()
            finally:
                if self._unzip_dir is not None:
                    shutil.rmtree(self._unzip_dir, ignore_errors=True)
                    self._unzip_dir = None
        elif self._unzip_dir is not None:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            self._unzip_dir = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class PythonPlant:
    """The plant FMU's slave class run in-process, without FMI: the baseline backend.

    Calls the same methods, in the same order, as the FMU's binary does, so
    results equal the FMU backend's.
    """

    def __init__(self, instance_name: str = "plant", log=_stderr_log):
        self._log = log
        self._name = instance_name
        self.reset()
        self.vr = {v.name: vr for vr, v in self._slave.vars.items()}
        self._out_vr = [self.vr[n] for n in OUTPUT_NAMES]
        self._tau_vr = [self.vr["tau"]]

    def _flush_log(self) -> str:
        """Forward the slave's queued messages; return the last error message ("" if none)."""
        error = ""
        for msg in self._slave.log_queue:
            self._log(self._name, msg.status.name, msg.category, msg.msg)
            if msg.status.name in ("error", "fatal"):
                error = msg.msg
        self._slave.log_queue.clear()
        return error

    def initialize(self, params: PendulumParameters, x0: PendulumState,
                   start_time: float = 0.0) -> None:
        s = self._slave
        names = (*parameter_names(), *INITIAL_STATE_NAMES)
        values = [*(getattr(params, n) for n in parameter_names()), *map(float, x0)]
        s.setup_experiment(start_time, None, None)
        s.enter_initialization_mode()
        s.set_real([self.vr[n] for n in names], values)
        s.exit_initialization_mode()
        error = self._flush_log()
        if error:
            raise PlantError(error)

    def outputs(self) -> tuple[float, float, float, float]:
        return tuple(self._slave.get_real(self._out_vr))

    def do_step(self, t: float, h: float, tau: float) -> bool:
        s = self._slave
        s.set_real(self._tau_vr, [tau])
        ok = s.do_step(t, h)
        if s.log_queue:
            error = self._flush_log()
            if error:
                raise PlantError(error)
        return bool(ok)

    def reset(self) -> None:
        """Like pythonfmu's fmi2Reset: a new instance of the slave class."""
        from furuta_pendulum_slave import FurutaPendulum

        self._slave = FurutaPendulum(instance_name=self._name, resources=None)
        self._slave.log_queue.clear()

    def close(self) -> None:
        self._slave.terminate()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
