"""One closed-loop run from a scenario to a CSV file, with the CLI's exit statuses."""

from __future__ import annotations

import sys
from pathlib import Path

from .config import Scenario
from .loop import RunResult, run_closed_loop
from .plant import FmuPlant, PythonPlant
from .results import check_writable, write_csv

EXIT_OK, EXIT_DIVERGED = 0, 3


def open_plant(backend: str, fmu: Path | None = None, instance_name: str = "plant"):
    """A plant driver: ``"fmu"`` (the FMU at ``fmu`` through fmpy) or ``"python"``."""
    if backend == "fmu":
        return FmuPlant(fmu, instance_name=instance_name)
    if backend == "python":
        return PythonPlant(instance_name=instance_name)
    raise ValueError(f"unknown backend {backend!r}; known: fmu, python")


def simulate(scenario: Scenario, backend: str = "fmu", fmu: Path | None = None) -> RunResult:
    """Run ``scenario`` on a fresh plant instance, always releasing it."""
    with open_plant(backend, fmu) as plant:
        return run_closed_loop(scenario, plant)


def report_divergence(result: RunResult, label: str = "") -> None:
    """Say on stderr where and why a run diverged."""
    prefix = f"{label}: " if label else ""
    print(f"{prefix}diverged at t = {result.diverged_at:.10g} s ({result.reason})",
          file=sys.stderr)


def run_to_csv(scenario: Scenario, out: Path, backend: str = "fmu",
               fmu: Path | None = None) -> int:
    """Run ``scenario``, write its CSV to ``out``; exit status 0, or 3 if it diverged."""
    check_writable(out)
    result = simulate(scenario, backend, fmu)
    write_csv(result.frame, out)
    if result.diverged:
        report_divergence(result)
        return EXIT_DIVERGED
    return EXIT_OK
