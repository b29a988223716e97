"""Plant drivers of the master: the FMU through fmpy, or the same slave in-process.

May import :mod:`cosim.fmu`, :mod:`cosim.variables`, :mod:`cosim.data`, furuta_model, the
interface names of :mod:`furuta_fmi.variables`, the slave the build generates
(:func:`fmu_src.packaging.models.load_slave`: the in-process backend) and fmpy (its
CVode, in :mod:`.model_exchange`).

Every driver is a :class:`PlantDriver`, the interface :mod:`cosim.loop` uses:

``initialize(params, x0, start_time)``
    set parameters and initial state (:meth:`PlantDriver.start_values`),
    enter and exit initialization mode;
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

:func:`open_plant` makes one by backend and interface; :func:`plant_fmu`
finds the default FMU (:data:`DEFAULT_PLANT`, through :mod:`cosim.data`).  fmpy is used
through :mod:`cosim.fmu`.

=========================  ================================================
:mod:`.driver`             :class:`PlantDriver`, the interface, and the errors
:mod:`.cosimulation`       :class:`FmuPlant` (the FMU's Co-Simulation) and
                           :class:`PythonPlant` (its slave in-process)
:mod:`.model_exchange`     :class:`ModelExchangePlant`: the FMU's Model
                           Exchange, integrated in the master
=========================  ================================================
"""

from __future__ import annotations

from pathlib import Path

from furuta_fmi.variables import CO_SIMULATION, MODEL_EXCHANGE

from cosim import data
from cosim.variables import PLANT

from .cosimulation import FmuPlant, PythonPlant
from .driver import (
    BACKENDS,
    INITIAL_STATE_NAMES,
    INTERFACES,
    FmuNotBuiltError,
    PlantDriver,
    PlantSettingError,
)

#: The default plant FMU, under a build folder (:mod:`cosim.data`): the native FMI 2.0
#: edition, which needs no Python inside and whose runs are bit-identical to those of the
#: pythonfmu edition ``FurutaPendulum.fmu`` (the demo's CSVs are the same bytes).
DEFAULT_PLANT = Path("native", f"{PLANT.model_identifier}.fmu")


def plant_fmu(fmu: str | Path | None = None) -> Path:
    """``fmu``, or the default plant (:data:`DEFAULT_PLANT`: a clone's ``build/``, else the
    package's own); FmuNotBuiltError if absent."""
    if fmu is not None:
        path = Path(fmu)
        if not path.is_file():
            raise FmuNotBuiltError(
                f"plant FMU not found: {path} (pass the path of a built FurutaPendulum.fmu)"
            )
        return path
    path = data.find(DEFAULT_PLANT)
    if path is None:
        raise FmuNotBuiltError(
            f"plant FMU not found: {DEFAULT_PLANT} in "
            f"{' or '.join(map(str, data.ROOTS))} "
            f"(run 'make fmu' in the project folder)"
        )
    return path


def open_plant(
    backend: str = "fmu",
    fmu: str | Path | None = None,
    instance_name: str = "plant",
    interface: str = CO_SIMULATION,
    rtol: float | None = None,
) -> PlantDriver:
    """A plant driver: ``"fmu"`` (the FMU at ``fmu``, default :func:`plant_fmu`) or ``"python"``.

    ``interface="model-exchange"`` integrates the FMU's Model Exchange
    interface in the master with CVode at the relative tolerance ``rtol``
    (:mod:`cosim.plant.model_exchange`).

    Raises
    ------
    PlantSettingError
        On an unknown backend or interface, or settings that do not go together
        (``rtol`` without Model Exchange, Model Exchange without the FMU).
    FmuNotBuiltError
        If the FMU is not there.
    """
    if backend not in BACKENDS:
        raise PlantSettingError(f"unknown backend {backend!r}; known: {', '.join(BACKENDS)}")
    if interface not in INTERFACES:
        raise PlantSettingError(f"unknown interface {interface!r}; known: {', '.join(INTERFACES)}")
    if interface == CO_SIMULATION and rtol is not None:
        raise PlantSettingError("rtol applies to the model-exchange interface only")
    if backend == "python":
        if interface != CO_SIMULATION:
            raise PlantSettingError("the model-exchange interface needs the fmu backend")
        return PythonPlant(instance_name=instance_name)
    path = plant_fmu(fmu)
    if interface == MODEL_EXCHANGE:
        from .model_exchange import ModelExchangePlant  # imports fmpy's CVode: on use

        return ModelExchangePlant(path, instance_name=instance_name, relative_tolerance=rtol)
    return FmuPlant(path, instance_name=instance_name)


__all__ = [
    "BACKENDS",
    "FmuNotBuiltError",
    "FmuPlant",
    "INITIAL_STATE_NAMES",
    "INTERFACES",
    "DEFAULT_PLANT",
    "PlantDriver",
    "PlantSettingError",
    "PythonPlant",
    "open_plant",
    "plant_fmu",
]
