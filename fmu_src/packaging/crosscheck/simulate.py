"""Simulating the bundle's FMU with fmpy, as its ``_ref.opt`` says and as fmpy's cross-check does.

What fmpy applies (``fmpy.simulation.Input`` and ``simulateCS``, fmpy 0.3.32)
-------------------------------------------------------------------------------
* At each communication point t_k the master sets the input interpolated at
  t_k with ``after_event=True``: at a repeated time stamp it takes the value
  *after* the jump, between samples it interpolates linearly; the value is
  held by the FMU over [t_k, t_k + h).  Time stamps are matched with
  ``math.isclose`` (relative 1e-9), so a jump written as ``7.0`` is found at
  the master's t = 700 * 0.01 = 7.000000000000001.
* The linear interpolation ``w0 v + (1 - w0) v`` between two equal samples can
  be one ulp off v (seen: 1.7e-18 N.m at 27 of the 1000 steps); physically
  nothing.
* The communication step is ``t_(k+1) - t_k`` with t_k = start + k h computed
  in floating point, so it is h only to within a few ulp (seen: up to
  1.6e-15 s off 0.01 s).  Fed exactly these torques and steps, the model
  package reproduces the FMU's result bit for bit (tests/packaging/test_crosscheck.py).
* Repeated time stamps are input events; an FMU that can handle a variable
  communication step size (this one can) gets an extra, shorter step at an
  event that is not on the grid.  The jumps here are on the grid.
* ``simulate_fmu`` for Co-Simulation uses ``output_interval`` as the
  communication step; ``step_size`` is only for Model Exchange's Euler.
  Without ``output_interval`` it takes DefaultExperiment's stepSize and
  doubles it while there would be more than 1000 steps.  fmpy's own
  cross-check (``python -m fmpy.cross_check --simulate``) passes ``step_size``
  only, never ``output_interval`` or ``StartTime``: it runs on the FMU's
  DefaultExperiment, not on ``_ref.opt``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from .reference import BundleError


def _read_opt(path: Path) -> tuple[dict, list[str]]:
    from fmpy.util import read_ref_opt_file

    try:
        opts = read_ref_opt_file(str(path))
    except FileNotFoundError:
        return {}, [f"{path.name} is missing"]
    except Exception as exc:  # fmpy raises bare Exception for a bad file
        return {}, [f"{path.name}: {exc}"]
    return opts, []


def _simulate(fmu: Path, label: str, opts: dict, signals, outputs, log: list):
    """Simulate ``fmu`` with fmpy, freeing the instance and the extracted folder."""
    from fmpy import extract, instantiate_fmu, read_model_description, simulate_fmu

    def logger(_env, _instance, status, _category, message):
        if status > 0 and message:  # warning and worse
            log.append(message.decode("utf-8", "replace"))

    unzipdir = extract(str(fmu))
    try:
        md = read_model_description(unzipdir, validate=False)
        instance = instantiate_fmu(unzipdir, md, fmi_type="CoSimulation",
                                   debug_logging=True, logger=logger)
        try:
            if label == "opt":
                # As _ref.opt says: the communication step is StepSize.
                return simulate_fmu(unzipdir, validate=False, model_description=md,
                                    fmu_instance=instance,
                                    start_time=opts["StartTime"], stop_time=opts["StopTime"],
                                    relative_tolerance=opts["RelTol"],
                                    output_interval=opts["StepSize"],
                                    input=signals, output=outputs)
            # As `python -m fmpy.cross_check --simulate` does (its __main__.simulate).
            return simulate_fmu(unzipdir, validate=False, model_description=md,
                                fmu_instance=instance,
                                step_size=None if opts["StepSize"] == 0 else opts["StepSize"],
                                stop_time=opts["StopTime"], input=signals, output=outputs)
        finally:
            instance.freeInstance()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)


RUN_LABELS = {"opt": "as _ref.opt (output_interval = StepSize)",
              "fmpy.cross_check": "as python -m fmpy.cross_check --simulate"}


def simulate_bundle(model_dir: Path, how: str = "opt", extra_outputs: tuple[str, ...] = ()):
    """Simulate the bundle's FMU from its ``_in.csv`` and ``_ref.opt`` with fmpy.

    Parameters
    ----------
    model_dir : Path
        The bundle's model folder.
    how : {"opt", "fmpy.cross_check"}
        ``"opt"``: communication step StepSize; ``"fmpy.cross_check"``: the
        arguments of fmpy's cross-check (step_size only).
    extra_outputs : tuple of str
        Variables to record besides the reference's outputs (e.g. ``"tau"``).

    Returns
    -------
    numpy structured array
        ``time`` [s] and the recorded variables, one row per communication point.
    """
    from fmpy.util import read_csv

    if how not in RUN_LABELS:
        raise ValueError(f"unknown way of simulating {how!r}; known: {', '.join(RUN_LABELS)}")
    model_dir = Path(model_dir)
    model = model_dir.name
    opts, problems = _read_opt(model_dir / f"{model}_ref.opt")
    if problems:
        raise BundleError(problems[0])
    reference = read_csv(str(model_dir / f"{model}_ref.csv"))
    signals = read_csv(str(model_dir / f"{model}_in.csv"))
    log: list[str] = []
    try:
        return _simulate(model_dir / f"{model}.fmu", how, opts, signals,
                         [*reference.dtype.names[1:], *extra_outputs], log)
    except Exception as exc:  # fmpy raises bare Exception / FMICallException
        detail = f" (FMU: {log[-1]})" if log else ""
        raise BundleError(f"simulation {RUN_LABELS[how]} failed: {exc}{detail}") from exc
