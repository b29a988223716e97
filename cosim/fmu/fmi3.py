"""An FMI 3.0 instance through fmpy, Co-Simulation or Model Exchange (:class:`Fmu3Instance`)."""

from __future__ import annotations

import ctypes

from furuta_fmi.variables import CO_SIMULATION

from .common import _STATUS, FmuError, RealPort, _Instance, stderr_log


class Float64Port(RealPort):
    """Fast access to a fixed list of Float64 variables of one FMI 3.0 instance.

    Every call is checked for a refusal logged at error too (:class:`Fmu3Instance`).
    """

    _GET, _SET = "fmi3GetFloat64", "fmi3SetFloat64"

    def _size_args(self):
        n = ctypes.c_size_t(self._n)
        return (self._vr, n, self._values, n)

    def get(self) -> tuple:
        """The current values."""
        self._instance.check(self._GET, self._get())
        return tuple(self._values)

    def set(self, values) -> None:
        """Set the values (as many as names)."""
        self._values[:] = values
        self._instance.check(self._SET, self._set())


class Fmu3Instance(_Instance):
    """An FMI 3.0 instance through fmpy, Co-Simulation by default.

    The same methods as :class:`FmuInstance`; ``interface="model-exchange"``
    instantiates the Model Exchange interface instead (for
    :mod:`cosim.plant.model_exchange`, which integrates it), where ``do_step`` is
    not available.  A refusal logged at status error by the FMU becomes
    :class:`FmuError`, also from calls whose status pythonfmu3 leaves at OK
    (it has no way to return another from Python).
    """

    _FMI = "fmi3"
    _PORT = Float64Port
    refuses_by_log = True

    def __init__(
        self,
        fmu_path,
        instance_name: str,
        log=stderr_log,
        required=(),
        interface: str = CO_SIMULATION,
    ):
        from fmpy.fmi3 import FMU3Model, FMU3Slave

        fmu_path, md, part = self._open_interface(fmu_path, instance_name, log, interface, required)
        cls = FMU3Slave if interface == CO_SIMULATION else FMU3Model
        self._logger = self._make_logger()
        self._instantiate(
            fmu_path,
            lambda folder: cls(
                guid=md.guid,
                unzipDirectory=folder,
                modelIdentifier=part.modelIdentifier,
                instanceName=instance_name,
            ),
            lambda slave: slave.instantiate(loggingOn=True, logMessage=self._logger),
        )
        if interface == CO_SIMULATION:
            from fmpy.fmi3 import fmi3Boolean, fmi3Float64

            self._step_flags = [fmi3Boolean() for _ in range(3)]
            self._step_end = fmi3Float64()
            self._step_args = (
                fmi3Boolean(True),
                *map(ctypes.byref, self._step_flags),
                ctypes.byref(self._step_end),
            )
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

    def _initialization_calls(self, start_values: dict, start_time: float) -> None:
        """The Float64 and Int32 start values in initialization mode (it takes the start time)."""
        other = [n for n in start_values if self.types[n] not in ("Float64", "Int32")]
        if other:
            raise FmuError(f"{self.name}: {', '.join(other)} are not Float64 or Int32 variables")
        reals = {n: v for n, v in start_values.items() if self.types[n] == "Float64"}
        integers = {n: v for n, v in start_values.items() if self.types[n] == "Int32"}
        s = self._slave
        s.enterInitializationMode(startTime=start_time)
        if reals:
            s.setFloat64([self.vr[n] for n in reals], [float(v) for v in reals.values()])
        if integers:
            s.setInt32([self.vr[n] for n in integers], [int(v) for v in integers.values()])
        s.exitInitializationMode()
