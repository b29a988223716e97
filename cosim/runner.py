"""One closed-loop run from a scenario to a CSV file, with the CLI's exit statuses."""

from __future__ import annotations

import sys
from pathlib import Path

from .config import Scenario
from .loop import COLUMNS, RunResult, run_closed_loop
from .plant import FmuPlant, PythonPlant
from .results import check_writable, write_rows

EXIT_OK, EXIT_DIVERGED = 0, 3


def open_plant(backend: str, fmu: Path | None = None, instance_name: str = "plant",
               interface: str = "co-simulation", rtol: float | None = None):
    """A plant driver: ``"fmu"`` (the FMU at ``fmu`` through fmpy) or ``"python"``.

    ``interface="model-exchange"`` (FMI 3.0 FMU only) integrates the FMU's Model
    Exchange interface in the master with CVode at the relative tolerance ``rtol``.
    """
    if backend == "fmu" and interface == "model-exchange":
        from .model_exchange import DEFAULT_RTOL, ModelExchangePlant

        return ModelExchangePlant(fmu, instance_name=instance_name,
                                  relative_tolerance=DEFAULT_RTOL if rtol is None else rtol)
    if interface != "co-simulation":
        raise ValueError(f"unknown interface {interface!r} for backend {backend!r}")
    if backend == "fmu":
        return FmuPlant(fmu, instance_name=instance_name)
    if backend == "python":
        return PythonPlant(instance_name=instance_name)
    raise ValueError(f"unknown backend {backend!r}; known: fmu, python")


def simulate(scenario: Scenario, backend: str = "fmu", fmu: Path | None = None,
             **plant_options) -> RunResult:
    """Run ``scenario`` on a fresh plant instance, always releasing it.

    ``plant_options`` (``interface``, ``rtol``) go to :func:`open_plant`.
    """
    with open_plant(backend, fmu, **plant_options) as plant:
        return run_closed_loop(scenario, plant)


def report_divergence(result: RunResult, label: str = "") -> None:
    """Say on stderr where and why a run diverged."""
    prefix = f"{label}: " if label else ""
    print(f"{prefix}diverged at t = {result.diverged_at:.10g} s ({result.reason})",
          file=sys.stderr)


def run_to_csv(scenario: Scenario, out: Path, backend: str = "fmu",
               fmu: Path | None = None, **plant_options) -> int:
    """Run ``scenario``, write its CSV to ``out``; exit status 0, or 3 if it diverged."""
    check_writable(out)
    result = simulate(scenario, backend, fmu, **plant_options)
    write_rows(result.rows, COLUMNS, out)
    if result.diverged:
        report_divergence(result)
        return EXIT_DIVERGED
    return EXIT_OK
