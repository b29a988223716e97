"""The plant drivers' interface (:class:`PlantDriver`), their errors and the names they use."""

from __future__ import annotations

from furuta_fmi.variables import INTERFACES
from furuta_model import PendulumParameters, PendulumState

from cosim.variables import INITIAL_STATE_NAMES, PLANT_OUTPUTS, TORQUE, plant_start_values

BACKENDS = ("fmu", "python")


class FmuNotBuiltError(FileNotFoundError):
    """The plant FMU is not where it is looked for."""


class PlantSettingError(ValueError):
    """A plant driver cannot be made with these settings (the message says why)."""


class PlantDriver:
    """What every plant driver offers (module docstring); a context manager."""

    @staticmethod
    def start_values(params: PendulumParameters, x0: PendulumState) -> dict:
        """The plant FMU's parameter values for ``params`` and the initial state ``x0``."""
        return plant_start_values(params, x0)

    def attach(self, fmu) -> None:
        """Take the instance ``fmu`` (:mod:`cosim.fmu`): its value references and fast ports."""
        self._fmu = fmu
        self.vr = fmu.vr
        # The port's own get as the instance's outputs(): one Python frame at a step.
        self.outputs = self._outputs = fmu.port(PLANT_OUTPUTS).get
        self._set_tau = fmu.port([TORQUE]).set

    @property
    def slave(self):
        """fmpy's object of the instance (for FMU-state calls)."""
        return self._fmu.slave

    def outputs(self) -> tuple[float, float, float, float]:
        return self._outputs()

    def reset(self) -> None:
        """Reset: the instance is as after instantiation, ready for ``initialize``."""
        self._fmu.reset()

    def close(self) -> None:
        """Terminate and free the instance and delete the extracted FMU."""
        self._fmu.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


__all__ = [
    "BACKENDS",
    "FmuNotBuiltError",
    "INITIAL_STATE_NAMES",
    "INTERFACES",
    "PlantDriver",
    "PlantSettingError",
    "TORQUE",
]
