"""The plant's Co-Simulation: the FMU through fmpy (:class:`FmuPlant`), or its slave in-process."""

from __future__ import annotations

from furuta_model import PendulumParameters, PendulumState

from cosim.fmu import FmuError, open_instance, stderr_log
from cosim.variables import PLANT, PLANT_OUTPUTS, REQUIRED_PLANT_NAMES, TORQUE

from .driver import PlantDriver


class FmuPlant(PlantDriver):
    """The plant FMU's Co-Simulation, instantiated with fmpy (:func:`cosim.fmu.open_instance`).

    Parameters
    ----------
    fmu_path : str or Path
        Path of a plant FMU (FMI 2.0 or 3.0).
    instance_name : str
    log : callable(instance, status, category, message), optional
        Receives the FMU's log messages; default: print them on stderr.
    """

    def __init__(self, fmu_path, instance_name: str = "plant", log=stderr_log):
        self.attach(open_instance(fmu_path, instance_name, log, required=REQUIRED_PLANT_NAMES))
        self.do_step = self._bound_step()

    def _bound_step(self):
        """``do_step(t, h, tau)`` as a closure over the step's C calls (cosim.fmu's bound
        functions): the torque into its preallocated array, its set and doStep with
        their fixed arguments; doStep is bound again when the step size changes.  The
        closure's names are its own: no attribute is looked up at a step."""
        fmu = self._fmu
        port = fmu.port([TORQUE])
        tau_value = port.values
        set_tau, _, set_name = port.raw_set()
        check, step_done, refuses = fmu.check, fmu.step_done, fmu.refuses_by_log
        step = start = bound_h = None

        def do_step(t: float, h: float, tau: float) -> bool:
            nonlocal step, start, bound_h
            tau_value[0] = tau
            status = set_tau()
            if status > 1 or refuses:
                check(set_name, status)
            if h != bound_h:
                step, start, _ = fmu.raw_do_step(h)
                bound_h = h
            start.value = t
            fmu.last_status = ""
            status = step()
            return status == 0 or step_done(status)

        return do_step

    def initialize(
        self, params: PendulumParameters, x0: PendulumState, start_time: float = 0.0
    ) -> None:
        """Set parameters and initial state and leave initialization mode."""
        self._fmu.initialize(self.start_values(params, x0), start_time)

    def do_step(self, t: float, h: float, tau: float) -> bool:
        """doStep(t, h) with ``tau`` held: True when done, False when discarded.

        An instance runs its own closure (:meth:`_bound_step`), which this method calls
        when reached through the class."""
        return self.__dict__["do_step"](t, h, tau)


class PythonPlant(PlantDriver):
    """The plant FMU's slave class run in-process, without FMI: the baseline backend.

    Calls the same methods, in the same order, as the FMU's binary does, so
    results equal the FMU backend's.
    """

    def __init__(self, instance_name: str = "plant", log=stderr_log):
        self._log = log
        self._name = instance_name
        self.reset()
        self.vr = {v.name: vr for vr, v in self._slave.vars.items()}
        self._out_vr = [self.vr[n] for n in PLANT_OUTPUTS]
        self._tau_vr = [self.vr[TORQUE]]

    @property
    def slave(self):
        """The slave object itself."""
        return self._slave

    def _flush_log(self) -> str:
        """Forward the slave's queued messages; return the last error message ("" if none)."""
        error = ""
        for msg in self._slave.log_queue:
            self._log(self._name, msg.status.name, msg.category, msg.msg)
            if msg.status.name in ("error", "fatal"):
                error = msg.msg
        self._slave.log_queue.clear()
        return error

    def initialize(
        self, params: PendulumParameters, x0: PendulumState, start_time: float = 0.0
    ) -> None:
        s = self._slave
        values = self.start_values(params, x0)
        s.setup_experiment(start_time, None, None)
        s.enter_initialization_mode()
        s.set_real([self.vr[n] for n in values], list(values.values()))
        s.exit_initialization_mode()
        error = self._flush_log()
        if error:
            raise FmuError(error)

    def outputs(self) -> tuple[float, float, float, float]:
        return tuple(self._slave.get_real(self._out_vr))

    def do_step(self, t: float, h: float, tau: float) -> bool:
        s = self._slave
        s.set_real(self._tau_vr, [tau])
        ok = s.do_step(t, h)
        if s.log_queue:
            error = self._flush_log()
            if error:
                raise FmuError(error)
        return bool(ok)

    def reset(self) -> None:
        """Like pythonfmu's fmi2Reset: a new instance of the slave class."""
        from fmu_src.packaging.models import load_slave

        self._slave = load_slave(PLANT.model_identifier, 2)(
            instance_name=self._name, resources=None
        )
        self._slave.log_queue.clear()

    def close(self) -> None:
        self._slave.terminate()


__all__ = ["FmuPlant", "PythonPlant"]
