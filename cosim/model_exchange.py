"""The plant's FMI 3.0 Model Exchange interface, integrated inside the master.

:class:`ModelExchangePlant` is a plant driver with the interface of
:mod:`cosim.plant` (``initialize``, ``outputs``, ``do_step``, ``reset``,
``close``): between two communication points it integrates the FMU's
continuous states with fmpy's CVode (SUNDIALS, BDF, the relative tolerance
given and an absolute tolerance of the same size, as fmpy's ``simulate_fmu``),
the torque held over the step.  The torque jumps at every communication
point, so the integrator is restarted there (``CVodeReInit``) from the
current state: no step of it spans a jump.

What this shows is how much of a Co-Simulation result is the plant's fixed
200 Hz RK4: the same closed loop with the same controller, the plant
integrated to a tight tolerance instead.
"""

from __future__ import annotations

import math

from furuta_model import PendulumParameters, PendulumState

from .fmu import FmuError, Fmu3Instance, fmi_version, stderr_log
from .plant import OUTPUT_NAMES, REQUIRED_NAMES, _attach, _start_values

#: Default relative tolerance of CVode: far below the RK4's truncation error.
DEFAULT_RTOL = 1e-10
# CVode's limit of internal steps per communication step; at rtol 1e-10 a
# 10 ms step takes a few dozen after a restart.
_MAX_STEPS_PER_INTERVAL = 100_000


class _NoInput:
    """fmpy's CVodeSolver calls ``input.apply`` only for event indicators; the plant has none."""

    @staticmethod
    def apply(_time, *args, **kwargs):
        return None


class ModelExchangePlant:
    """The plant FMU's Model Exchange interface, integrated by CVode between communication points.

    Parameters
    ----------
    fmu_path : str or Path
        An FMI 3.0 plant FMU with a Model Exchange interface
        (``build/fmi3/FurutaPendulum.fmu``).
    instance_name : str
    log : callable(instance, status, category, message), optional
    relative_tolerance : float
        CVode's relative tolerance (and absolute tolerance) [1].

    Raises
    ------
    cosim.fmu.FmuError
        If the FMU is not FMI 3.0 or has no Model Exchange interface.
    ValueError
        If ``relative_tolerance`` is not finite and in (0, 1).
    """

    def __init__(self, fmu_path, instance_name: str = "plant", log=stderr_log,
                 relative_tolerance: float = DEFAULT_RTOL):
        if not (math.isfinite(relative_tolerance) and 0.0 < relative_tolerance < 1.0):
            raise ValueError(f"relative tolerance must be in (0, 1), got {relative_tolerance!r}")
        version = fmi_version(fmu_path)
        if not version.startswith("3."):
            raise FmuError(f"{fmu_path} is FMI {version}: Model Exchange needs the FMI 3.0 "
                           f"plant (build/fmi3/FurutaPendulum.fmu)")
        self.relative_tolerance = relative_tolerance
        _attach(self, Fmu3Instance(fmu_path, instance_name, log, interface="model-exchange",
                                   required=REQUIRED_NAMES))
        self._solver = None

    @property
    def slave(self):
        """fmpy's FMU3Model of the instance."""
        return self._fmu.slave

    def initialize(self, params: PendulumParameters, x0: PendulumState,
                   start_time: float = 0.0) -> None:
        """Set parameters and initial state, initialize, enter continuous-time mode."""
        from fmpy.sundials import CVodeSolver

        self._fmu.initialize(_start_values(params, x0), start_time)
        m = self._fmu.slave
        m.setTime(start_time)
        # The plant has no events: one update settles the discrete states.
        m.updateDiscreteStates()
        m.enterContinuousTimeMode()
        self._solver = CVodeSolver(
            nx=len(OUTPUT_NAMES), nz=0, get_x=m.getContinuousStates,
            set_x=m.setContinuousStates, get_dx=m.getContinuousStateDerivatives,
            get_z=m.getEventIndicators, get_nominals=m.getNominalsOfContinuousStates,
            set_time=m.setTime, input=_NoInput(), startTime=start_time,
            relativeTolerance=self.relative_tolerance, maxNumSteps=_MAX_STEPS_PER_INTERVAL)
        self._fmu.check("initialization", 0)

    def outputs(self) -> tuple[float, float, float, float]:
        return self._outputs()

    def do_step(self, t: float, h: float, tau: float) -> bool:
        """Integrate from ``t`` to ``t + h`` with ``tau`` held; False if CVode fails."""
        if self._solver is None:
            raise FmuError(f"{self._fmu.name}: do_step before initialize")
        self._set_tau((tau,))
        solver = self._solver
        solver.reset(t)  # tau jumped at t: restart the multistep method here
        try:
            _, _, t_end = solver.step(t, t + h)
        except RuntimeError as exc:  # CVode's failure (e.g. non-finite derivatives)
            self._fmu.check("fmi3GetContinuousStateDerivatives", 0)
            self._fmu.last_message = str(exc)
            return False
        self._fmu.slave.setTime(t_end)
        self._fmu.check("fmi3GetContinuousStateDerivatives", 0)
        return True

    def reset(self) -> None:
        """fmi3Reset: the instance is as after instantiation, ready for ``initialize``."""
        self._solver = None
        self._fmu.reset()

    def close(self) -> None:
        """Terminate and free the instance and delete the extracted FMU."""
        self._solver = None
        self._fmu.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
