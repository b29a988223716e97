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
* Model Exchange (an ``me`` bundle): ``simulate_fmu`` integrates with its
  CVode at ``RelTol`` and stops at every input event, so the torque staircase
  is applied exactly; with ``record_events=False`` it samples the grid only
  (by default it records each jump's time twice,
  before and after the event: 1006 rows instead of 1001).
  ``python -m fmpy.cross_check`` passes no FMI type:
  fmpy then simulates an FMU that has both interfaces, as the FMI 3.0 plant
  has, as Co-Simulation, also from the ``me`` folder; the second run here does
  the same.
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


_FMPY_TYPES = {"cs": "CoSimulation", "me": "ModelExchange"}


def _simulate(fmu: Path, label: str, opts: dict, signals, outputs, log: list, fmi_type: str = "cs"):
    """Simulate ``fmu`` with fmpy, freeing the instance and the extracted folder."""
    from fmpy import extract, instantiate_fmu, read_model_description, simulate_fmu

    def record(status, message):
        if status > 0 and message:  # warning and worse
            log.append(message.decode("utf-8", "replace"))

    unzipdir = extract(str(fmu))
    try:
        md = read_model_description(unzipdir, validate=False)
        if label == "opt":
            kind = _FMPY_TYPES[fmi_type]
        else:  # fmpy's choice when no type is given: Co-Simulation if there is one
            kind = "CoSimulation" if md.coSimulation is not None else "ModelExchange"
        if md.fmiVersion.startswith("3."):  # FMI 3's logMessage has no instance argument

            def logger(_env, status, _category, message):
                record(status, message)
        else:

            def logger(_env, _instance, status, _category, message):
                record(status, message)

        instance = instantiate_fmu(unzipdir, md, fmi_type=kind, debug_logging=True, logger=logger)
        try:
            if label == "opt":
                # As _ref.opt says: the communication (output) step is StepSize;
                # Model Exchange records no extra rows at the input's jumps.
                return simulate_fmu(
                    unzipdir,
                    validate=False,
                    model_description=md,
                    fmu_instance=instance,
                    fmi_type=kind,
                    record_events=False,
                    start_time=opts["StartTime"],
                    stop_time=opts["StopTime"],
                    relative_tolerance=opts["RelTol"],
                    output_interval=opts["StepSize"],
                    input=signals,
                    output=outputs,
                )
            # As `python -m fmpy.cross_check --simulate` does (its __main__.simulate).
            return simulate_fmu(
                unzipdir,
                validate=False,
                model_description=md,
                fmu_instance=instance,
                fmi_type=kind,
                step_size=None if opts["StepSize"] == 0 else opts["StepSize"],
                stop_time=opts["StopTime"],
                input=signals,
                output=outputs,
            )
        finally:
            instance.freeInstance()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)


RUN_LABELS = {
    "opt": "as _ref.opt (output_interval = StepSize)",
    "fmpy.cross_check": "as python -m fmpy.cross_check --simulate",
}


def simulate_bundle(
    model_dir: Path, how: str = "opt", extra_outputs: tuple[str, ...] = (), fmi_type: str = "cs"
):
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
    fmi_type : {"cs", "me"}
        The interface the ``"opt"`` run simulates.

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
        return _simulate(
            model_dir / f"{model}.fmu",
            how,
            opts,
            signals,
            [*reference.dtype.names[1:], *extra_outputs],
            log,
            fmi_type,
        )
    except Exception as exc:  # fmpy raises bare Exception / FMICallException
        detail = f" (FMU: {log[-1]})" if log else ""
        raise BundleError(f"simulation {RUN_LABELS[how]} failed: {exc}{detail}") from exc
