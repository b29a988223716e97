"""The Python API: one run or a sweep from Python, the results as pandas objects.

Re-exported at package level, lazily (``import cosim`` imports nothing
heavy): :func:`cosim.make_scenario`, :func:`cosim.simulate`,
:func:`cosim.sweep`, :func:`cosim.compute_metrics`.  Without ``fmu`` they use
the default plant, the native FMI 2.0 edition: a clone's
``build/native/FurutaPendulum.fmu`` (``make fmu``), else the one the package
carries, found from this package's location, not from the working directory
(:func:`cosim.plant.plant_fmu`, :mod:`cosim.data`).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from furuta_fmi.variables import CO_SIMULATION

from . import interrupts
from .plant import plant_fmu


def simulate(
    scenario,
    fmu: str | Path | None = None,
    backend: str = "fmu",
    *,
    interface: str = CO_SIMULATION,
    rtol: float | None = None,
):
    """Run ``scenario`` once on a new plant instance and return its :class:`cosim.RunResult`.

    Parameters
    ----------
    scenario : cosim.config.Scenario
        From :func:`cosim.make_scenario`.
    fmu : path, optional
        The plant FMU (default: :data:`cosim.plant.DEFAULT_PLANT`, the native edition).
    backend : {"fmu", "python"}
        ``fmu``: the FMU through fmpy; ``python``: the same slave class
        in-process, without FMI (``fmu`` is not used).
    interface : {"co-simulation", "model-exchange"}
        ``model-exchange``: the FMU's Model Exchange interface (FMI 3.0, or a
        native edition's FMI 2.0),
        integrated in the master with CVode at relative tolerance ``rtol``.

    Returns
    -------
    RunResult
        ``frame`` (pandas DataFrame of the CSV's columns: ``time theta1 theta2
        omega1 omega2 tau`` and the columns the controller logs, for the SMC
        variants ``s d_hat kappa``; with a sensor model then ``theta1_meas
        theta2_meas``), ``diverged_at`` [s] or None, ``reason``.

    Raises
    ------
    FmuNotBuiltError
        If the FMU is not there.
    cosim.plant.PlantSettingError
        If the backend, interface and ``rtol`` do not go together.
    TypeError
        If ``scenario`` is not a Scenario.
    """
    from .config import Scenario
    from .loop import run_closed_loop
    from .plant import open_plant

    if not isinstance(scenario, Scenario):
        raise TypeError(
            f"scenario must be a cosim Scenario (cosim.make_scenario), "
            f"got {type(scenario).__name__}"
        )
    # Ctrl-C raises KeyboardInterrupt at a step boundary, never inside the FMU;
    # the with block frees the instance.
    with interrupts.held(), open_plant(backend, fmu, interface=interface, rtol=rtol) as plant:
        return run_closed_loop(scenario, plant)


def sweep(
    grid=(),
    controllers=None,
    controller_params: dict | None = None,
    *,
    preset: str = "demo",
    monte_carlo: int = 0,
    param_error_max: float | None = None,
    seed: int = 0,
    t_end: float | None = None,
    workers: int | None = 0,
    scheduler: str | None = None,
    progress: bool = False,
    fmu: str | Path | None = None,
    out: str | Path | None = None,
    resume: bool = False,
    overwrite: bool = False,
    plant_file: str | Path | None = None,
):
    """Run a sweep, the specification of ``python -m cosim sweep``; its rows as a DataFrame.

    Parameters
    ----------
    grid : iterable of str, or dict
        Axes as ``--grid`` takes them (``["theta2_0=-0.3:0.3:13", "lambda_u=1,3"]``)
        or ``{name: values}`` (a sequence, or the text after ``=``).
    controllers : str or sequence of str, optional
        As ``--controllers`` (default: the three SMC variants); ``lqr`` and
        plug-ins (``"my.py:Mine"``) too.
    controller_params : dict, optional
        Controller parameters fixed for every run (``--controller-param``).
    preset, monte_carlo, param_error_max, seed, t_end
        As the flags ``--preset --monte-carlo --param-error-max --seed --t-end``.
    workers : int or None
        0 (default): in this process, without Dask; N: a LocalCluster of N
        processes; None: one per core.
    scheduler : str, optional
        Address of an existing Dask cluster instead.
    progress : bool
        Progress bar on stderr.
    fmu : path, optional
        Plant FMU (default: the project's).
    out : path, optional
        Also keep the CSV there (default: a temporary file, removed);
        ``resume`` and ``overwrite`` as the flags.
    plant_file : path, optional
        A FIT.json of :func:`cosim.identify`: its parameters are every run's
        plant (``--plant-file``); an axis ``plant.NAME`` of ``grid`` sweeps one
        of them instead (:func:`cosim.identification.around` makes such axes).

    Returns
    -------
    pandas.DataFrame
        One row per run, the columns of the sweep's CSV.

    Raises
    ------
    SweepSpecError
        On an invalid specification (before any run).
    SweepError
        If runs failed or the cluster was lost (with ``out``, the finished rows stay there).
    """
    import pandas as pd

    from .studies.sweep import SweepError, build_spec, open_executor, plan_runs, run_sweep

    if plant_file is not None:
        from .identification import plant_axes, read_fit

        axes = list(grid.items()) if isinstance(grid, dict) else list(grid)
        grid = [*plant_axes(read_fit(plant_file), axes), *axes]
    spec = build_spec(
        grid,
        controllers,
        controller_params,
        preset=preset,
        monte_carlo=monte_carlo,
        param_error_max=param_error_max,
        seed=seed,
        t_end=t_end,
    )
    plan_runs(spec)  # a bad grid point fails before a cluster starts
    path = plant_fmu(fmu)
    with tempfile.TemporaryDirectory(prefix="cosim-sweep-") as tmp:
        target = Path(out) if out is not None else Path(tmp) / "sweep.csv"
        with open_executor(workers, scheduler) as executor:
            summary = run_sweep(
                spec, target, path, executor, resume=resume, overwrite=overwrite, progress=progress
            )
        if summary.failed:
            index, message = summary.failed[0]
            raise SweepError(
                f"{len(summary.failed)} of {summary.total} runs failed (first: "
                f"run {index}: {message})"
            )
        return pd.read_csv(target)
