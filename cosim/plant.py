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

fmpy is used through :mod:`cosim.fmu`.
"""

from __future__ import annotations

from furuta_model import PendulumParameters, PendulumState, parameter_names

from .fmu import FmuError, open_instance, stderr_log

#: Output variables of the plant FMU, in state-vector order.
OUTPUT_NAMES = PendulumState._fields
#: Initial-state parameters of the plant FMU, in state-vector order.
INITIAL_STATE_NAMES = tuple(f"{n}_0" for n in PendulumState._fields)

#: The plant failed or refused a call; see :class:`cosim.fmu.FmuError`.
PlantError = FmuError

#: Variables a plant FMU must have, whatever its FMI version and interface.
REQUIRED_NAMES = (*parameter_names(), *INITIAL_STATE_NAMES, "tau", *OUTPUT_NAMES)


def _attach(plant, fmu) -> None:
    """Give ``plant`` the instance ``fmu``, its value references and fast ports."""
    plant._fmu = fmu
    plant.vr = fmu.vr
    plant._outputs = fmu.port(OUTPUT_NAMES).get
    plant._set_tau = fmu.port(["tau"]).set


def _start_values(params: PendulumParameters, x0: PendulumState) -> dict:
    """The plant FMU's parameter values for ``params`` and initial state ``x0``."""
    return {**{n: getattr(params, n) for n in parameter_names()},
            **dict(zip(INITIAL_STATE_NAMES, map(float, x0)))}


class FmuPlant:
    """The plant FMU, instantiated with fmpy (through :class:`cosim.fmu.FmuInstance`).

    Parameters
    ----------
    fmu_path : str or Path
        Path of ``FurutaPendulum.fmu``.
    instance_name : str
    log : callable(instance, status, category, message), optional
        Receives the FMU's log messages; default: print them on stderr.
    """

    def __init__(self, fmu_path, instance_name: str = "plant", log=stderr_log):
        _attach(self, open_instance(fmu_path, instance_name, log, required=REQUIRED_NAMES))
        self._do_step = self._fmu.do_step

    @property
    def slave(self):
        """fmpy's FMU2Slave of the instance (for FMU-state calls)."""
        return self._fmu.slave

    def initialize(self, params: PendulumParameters, x0: PendulumState,
                   start_time: float = 0.0) -> None:
        """Set parameters and initial state and leave initialization mode."""
        self._fmu.initialize(_start_values(params, x0), start_time)

    def outputs(self) -> tuple[float, float, float, float]:
        return self._outputs()

    def do_step(self, t: float, h: float, tau: float) -> bool:
        self._set_tau((tau,))
        return self._do_step(t, h)

    def reset(self) -> None:
        """fmi2Reset: the instance is as after instantiation, ready for ``initialize``."""
        self._fmu.reset()

    def close(self) -> None:
        """Terminate and free the instance and delete the extracted FMU."""
        self._fmu.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class PythonPlant:
    """The plant FMU's slave class run in-process, without FMI: the baseline backend.

    Calls the same methods, in the same order, as the FMU's binary does, so
    results equal the FMU backend's.
    """

    def __init__(self, instance_name: str = "plant", log=stderr_log):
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
        values = _start_values(params, x0)
        s.setup_experiment(start_time, None, None)
        s.enter_initialization_mode()
        s.set_real([self.vr[n] for n in values], list(values.values()))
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
