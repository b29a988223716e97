"""The plant's Model Exchange interface (FMI 2.0 or 3.0), integrated inside the master.

:class:`ModelExchangePlant` is a plant driver (:class:`cosim.plant.PlantDriver`):
between two communication points it integrates the FMU's continuous states with
fmpy's CVode (SUNDIALS, BDF, the relative tolerance given and an absolute tolerance of
the same size, as fmpy's ``simulate_fmu``),
the torque held over the step.  The torque jumps at every communication
point, so the integrator is restarted there (``CVodeReInit``) from the
current state: no step of it spans a jump.

What this shows is how much of a Co-Simulation result is the plant's fixed
200 Hz RK4: the same closed loop with the same controller, the plant
integrated to a tight tolerance instead.
"""

from __future__ import annotations

import math

from furuta_fmi.variables import MODEL_EXCHANGE
from furuta_model import PendulumParameters, PendulumState

from cosim.fmu import (
    Fmu3Instance,
    FmuError,
    FmuInstance,
    fmi_version,
    model_description,
    stderr_log,
)
from cosim.variables import PLANT_OUTPUTS, REQUIRED_PLANT_NAMES

from .driver import PlantDriver, PlantSettingError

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


class ModelExchangePlant(PlantDriver):
    """The plant FMU's Model Exchange interface, integrated by CVode between communication points.

    Parameters
    ----------
    fmu_path : str or Path
        A plant FMU with a Model Exchange interface: FMI 3.0
        (``build/fmi3/FurutaPendulum.fmu``, ``build/native/fmi3/FurutaPendulum.fmu``)
        or FMI 2.0 (``build/native/FurutaPendulum.fmu``).
    instance_name : str
    log : callable(instance, status, category, message), optional
    relative_tolerance : float, optional
        CVode's relative tolerance (and absolute tolerance) [1]; default
        :data:`DEFAULT_RTOL`.

    Raises
    ------
    cosim.plant.PlantSettingError
        If the FMU has no Model Exchange interface (the FMI 2.0 pythonfmu
        edition), or ``relative_tolerance`` is not finite and in (0, 1).
    cosim.fmu.FmuError
        If the FMU has no Model Exchange interface.
    """

    def __init__(
        self,
        fmu_path,
        instance_name: str = "plant",
        log=stderr_log,
        relative_tolerance: float | None = None,
    ):
        if relative_tolerance is None:
            relative_tolerance = DEFAULT_RTOL
        if not (math.isfinite(relative_tolerance) and 0.0 < relative_tolerance < 1.0):
            raise PlantSettingError(
                f"relative tolerance must be in (0, 1), got {relative_tolerance!r}"
            )
        if model_description(fmu_path).modelExchange is None:
            raise PlantSettingError(
                f"{fmu_path} has no Model Exchange interface; these FMUs have one: "
                f"build/fmi3/FurutaPendulum.fmu, build/native/FurutaPendulum.fmu, "
                f"build/native/fmi3/FurutaPendulum.fmu"
            )
        self.fmi3 = fmi_version(fmu_path).startswith("3.")
        self.relative_tolerance = relative_tolerance
        instance = Fmu3Instance if self.fmi3 else FmuInstance
        self.attach(
            instance(
                fmu_path,
                instance_name,
                log,
                interface=MODEL_EXCHANGE,
                required=REQUIRED_PLANT_NAMES,
            )
        )
        self._solver = None
        self._derivatives_call = (
            "fmi3GetContinuousStateDerivatives" if self.fmi3 else "fmi2GetDerivatives"
        )

    def initialize(
        self, params: PendulumParameters, x0: PendulumState, start_time: float = 0.0
    ) -> None:
        """Set parameters and initial state, initialize, enter continuous-time mode."""
        from fmpy.sundials import CVodeSolver

        self._fmu.initialize(self.start_values(params, x0), start_time)
        m = self._fmu.slave
        m.setTime(start_time)
        # The plant has no events: one update settles the discrete states.
        if self.fmi3:
            m.updateDiscreteStates()
        else:
            m.newDiscreteStates()
        m.enterContinuousTimeMode()
        self._solver = CVodeSolver(
            nx=len(PLANT_OUTPUTS),
            nz=0,
            get_x=m.getContinuousStates,
            set_x=m.setContinuousStates,
            get_dx=m.getContinuousStateDerivatives if self.fmi3 else m.getDerivatives,
            get_z=m.getEventIndicators,
            get_nominals=m.getNominalsOfContinuousStates,
            set_time=m.setTime,
            input=_NoInput(),
            startTime=start_time,
            relativeTolerance=self.relative_tolerance,
            maxNumSteps=_MAX_STEPS_PER_INTERVAL,
        )
        self._fmu.check("initialization", 0)

    def do_step(self, t: float, h: float, tau: float) -> bool:
        """Integrate from ``t`` to ``t + h`` with ``tau`` held; False if CVode fails."""
        if self._solver is None:
            raise FmuError(f"{self._fmu.name}: do_step before initialize")
        self._set_tau((tau,))
        solver = self._solver
        solver.reset(t)  # tau jumped at t: restart the multistep method here
        fmu = self._fmu
        fmu.last_status = ""
        try:
            _, _, t_end = solver.step(t, t + h)
        except RuntimeError as exc:  # CVode's failure (e.g. non-finite derivatives)
            if fmu.last_status in ("error", "fatal"):
                # The FMU refused the derivatives inside CVode's callback (a status error,
                # or NaN behind OK from pythonfmu3), which CVode reports as its own
                # failure: the FMU's words, not a divergence.
                raise FmuError(f"{fmu.name}: {self._derivatives_call}: {fmu.last_message}") from exc
            fmu.last_message = str(exc)
            return False
        self._fmu.slave.setTime(t_end)
        self._fmu.check(self._derivatives_call, 0)
        return True

    def reset(self) -> None:
        """fmi3Reset: the instance is as after instantiation, ready for ``initialize``."""
        self._solver = None
        super().reset()

    def close(self) -> None:
        """Terminate and free the instance and delete the extracted FMU."""
        self._solver = None
        super().close()
