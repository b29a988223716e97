"""FMI cross-check bundle of the plant FMU: ``python -m cosim.crosscheck``.

Writes the exporter's part of the FMI cross-check for ``FurutaPendulum.fmu``
and checks it the way the cross-check does.  Conventions are those of the FMI
Cross-Check Rules 4.1 (``FMI-CROSS-CHECK-RULES.md`` of modelica/fmi-cross-check,
Sec. 9.1.4 "Files to submit", 9.1.5 "Directory Structure", Appendix B "CSV
Rules") and of fmpy's cross-check code (``fmpy.cross_check``, ``fmpy.util``)::

    <out>/fmus/2.0/cs/<platform>/<tool>/<version>/FurutaPendulum/
        FurutaPendulum.fmu        the FMU, copied byte for byte
        FurutaPendulum_in.csv     the input tau(t) [N.m]
        FurutaPendulum_ref.csv    reference outputs at every communication point
        FurutaPendulum_ref.opt    StartTime, StopTime, StepSize, RelTol
        README.md                 what the bundle is and how it was made

``<tool>/<version>`` come from the FMU's ``generationTool`` ("PythonFMU 0.7.0"),
``<platform>`` is fmpy's name of this host's platform (``linux64`` here).

The experiment
--------------
The FMU's default start values (paper parameters, theta2(0) = 0.4 rad): an
importer of the cross-check runs the FMU with its defaults, so the reference
must start there.  The input is a torque staircase (:data:`TORQUE_STEPS`):
piecewise constant, with jumps only at communication points, written with a
repeated time stamp at each jump (Appendix B's example).  Between jumps every
interpolation rule gives the same value, and the FMU holds ``tau`` over each
communication step anyway (zero-order hold, ``canInterpolateInputs="false"``),
so any importer whose communication grid contains the jump times feeds the FMU
exactly the staircase.  A smooth signal would not be well defined: the torque
the FMU sees would depend on the importer's step and its sampling.

The reference is computed independently of the FMU: ``scipy.integrate.solve_ivp``
(DOP853, rtol :data:`REFERENCE_RTOL`, atol :data:`REFERENCE_ATOL`) on
:func:`furuta_model.dynamics`, the one copy of the equations of motion,
integrated over each communication step [t_k, t_k + h] with the torque held.
The FMU integrates the same equations with classic RK4 at 200 Hz, so the two
differ by RK4's truncation error only.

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
  package reproduces the FMU's result bit for bit (tests/test_crosscheck.py).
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

The check (:func:`check_bundle`) therefore simulates twice: as ``_ref.opt``
says (``output_interval = StepSize``) and exactly as ``fmpy.cross_check`` does,
and needs both to pass.

Exit status
-----------
0  the bundle was written and passed its check (or ``--check`` passed)
1  it failed the check (one line per problem on stderr; no bundle is left at
   the destination, as make's ``.DELETE_ON_ERROR`` would do), or the FMU is
   missing or unreadable
2  usage error (one line on stderr)
"""

from __future__ import annotations

import argparse
import math
import re
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from furuta_model import (INPUT_INFO, STATE_INFO, ParameterError, PendulumParameters,
                          PendulumState, dynamics, parameter_info, parameter_names)

from cosim.results import write_csv

EXIT_PASS, EXIT_FAIL, EXIT_USAGE = 0, 1, 2

DEFAULT_FMU = Path("build") / "FurutaPendulum.fmu"
DEFAULT_OUT = Path("build") / "cross-check"

FMI_VERSION = "2.0"
FMI_TYPE = "cs"

#: Experiment of the bundle [s]: the paper's run length and the master's 100 Hz.
START_TIME, STOP_TIME, STEP_SIZE = 0.0, 10.0, 0.01

#: Input staircase: (time [s] from which the torque holds, torque tau [N.m]).
#: Free fall for 1 s, then alternating pushes of the base of at most 0.01 N.m.
#: Measured: theta1 in [-0.33, 2.78] rad, theta2 from 0.4 rad through hanging
#: (pi) to 5.68 rad (0.6 rad short of upright on the other side) and back,
#: |omega1| <= 20.3 rad/s, |omega2| <= 15.4 rad/s: smooth, no full turn.
TORQUE_STEPS: tuple[tuple[float, float], ...] = (
    (0.0, 0.0), (1.0, 0.01), (3.0, -0.01), (5.0, 0.005), (7.0, -0.005), (9.0, 0.0))

#: solve_ivp tolerances of the reference.  DOP853 at these tolerances is about
#: 1e-9 off the exact solution, far below the 1e-4 relative error of the FMU's
#: 200 Hz RK4 that the comparison has to resolve.
REFERENCE_RTOL = 1e-10
REFERENCE_ATOL = 1e-12

#: Fraction of samples of any signal allowed outside fmpy's validate_result
#: band.  The cross-check marks a result "passed" below 0.1 and green only at
#: 0; the bundle must be green.
MAX_OUTLIER_FRACTION = 0.0

#: Bound on max |FMU - reference| / range(reference) per output.
#: validate_result's band is 10 % of the range wide and would hide a wrong
#: integrator; the FMU's 200 Hz RK4 is measured at 6.8e-5 here (theta1; the
#: Richardson estimate of its truncation error agrees within 5 %), so 1e-3
#: leaves a factor of about 15 and still catches a step-size or equation error.
MAX_RELATIVE_DEVIATION = 1e-3

# Times in the CSV files are multiples of StepSize.  Written with 12
# significant digits, the binary noise of k * h (about 1e-16 s) disappears
# and a microsecond stays resolved up to 1e6 s.
_TIME_DIGITS = 12
# A time that should be on the grid: k h computed in floating point is a few
# ulp off an integer multiple, a real mismatch a whole fraction of a step.
_GRID_TOLERANCE = 1e-9
# Rule of Appendix B: no CSV file larger than 1 MB.
_MAX_CSV_BYTES = 1_000_000
# A plain number of Appendix B: a C floating point literal without suffix.
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_OPT_KEYS = ("StartTime", "StopTime", "StepSize", "RelTol")

OUTPUT_NAMES = PendulumState._fields
INPUT_NAMES = tuple(INPUT_INFO)


class BundleError(RuntimeError):
    """The bundle cannot be made: missing or unusable FMU, unwritable folder."""


# -- the experiment -----------------------------------------------------------

def step_count(start: float = START_TIME, stop: float = STOP_TIME,
               step: float = STEP_SIZE) -> int:
    """Number N of communication steps of size ``step`` [s] from ``start`` to ``stop``."""
    if not (step > 0.0 and math.isfinite(step) and stop > start):
        raise BundleError(f"need StepSize > 0 and StopTime > StartTime, got "
                          f"{start!r}, {stop!r}, {step!r}")
    n = round((stop - start) / step)
    if abs(n * step - (stop - start)) > _GRID_TOLERANCE * max(1.0, abs(stop - start)):
        raise BundleError(f"StopTime - StartTime = {stop - start!r} s is not a whole "
                          f"number of steps of {step!r} s")
    return n


def grid_index(t: float, start: float = START_TIME, step: float = STEP_SIZE) -> int:
    """The k with t = start + k step [s], or BundleError if ``t`` is off the grid."""
    k = round((t - start) / step)
    if abs(start + k * step - t) > _GRID_TOLERANCE * max(1.0, abs(t)):
        raise BundleError(f"torque jump at t = {t!r} s is not a communication point "
                          f"(multiple of {step!r} s from {start!r} s)")
    return k


def held_torques(steps=TORQUE_STEPS, start: float = START_TIME, stop: float = STOP_TIME,
                 step: float = STEP_SIZE) -> np.ndarray:
    """Torque tau_k [N.m] held over each communication step [t_k, t_k + h), k = 0..N-1."""
    n = step_count(start, stop, step)
    if not steps or grid_index(steps[0][0], start, step) != 0:
        raise BundleError(f"the torque staircase must start at StartTime = {start!r} s")
    taus = np.empty(n)
    bounds = [grid_index(t, start, step) for t, _ in steps] + [n]
    if any(b1 <= b0 for b0, b1 in zip(bounds, bounds[1:])):
        raise BundleError("torque jumps must be increasing and before StopTime")
    for (_, tau), k0, k1 in zip(steps, bounds, bounds[1:]):
        if not math.isfinite(tau):
            raise BundleError(f"torque {tau!r} is not finite")
        taus[k0:k1] = tau
    return taus


def _file_time(t: float) -> float:
    return float(f"{t:.{_TIME_DIGITS}g}")


def input_table(steps=TORQUE_STEPS, start: float = START_TIME,
                stop: float = STOP_TIME, step: float = STEP_SIZE) -> pd.DataFrame:
    """The input file's rows: the staircase with a repeated time stamp at each jump."""
    held_torques(steps, start, stop, step)  # validates the staircase
    rows = [(_file_time(start), steps[0][1])]
    for (_, before), (t, after) in zip(steps, steps[1:]):
        rows += [(_file_time(t), before), (_file_time(t), after)]
    rows.append((_file_time(stop), steps[-1][1]))
    return pd.DataFrame(rows, columns=["time", *INPUT_NAMES])


def plant_from_start_values(model_description) -> tuple[PendulumParameters, PendulumState]:
    """Parameters and initial state that the FMU's default start values define.

    The cross-check runs the FMU with its defaults, so the reference must use
    the start values of the modelDescription, not this project's defaults.
    """
    starts = {v.name: v.start for v in model_description.modelVariables}
    names = (*parameter_names(), *(f"{n}_0" for n in OUTPUT_NAMES))
    missing = [n for n in names if starts.get(n) is None]
    if missing:
        raise BundleError(f"the FMU has no start value for {', '.join(missing)}")
    try:
        params = PendulumParameters(**{n: float(starts[n]) for n in parameter_names()})
    except (ParameterError, ValueError) as exc:
        raise BundleError(f"the FMU's default parameters are invalid: {exc}") from exc
    x0 = PendulumState(*(float(starts[f"{n}_0"]) for n in OUTPUT_NAMES))
    return params, x0


def reference_solution(params: PendulumParameters, x0: PendulumState, taus: np.ndarray,
                       start: float = START_TIME, step: float = STEP_SIZE) -> pd.DataFrame:
    """Outputs at t_k = start + k step, k = 0..N, by solve_ivp with tau_k held on [t_k, t_k+1].

    Parameters
    ----------
    params : PendulumParameters
    x0 : PendulumState
        State at ``start`` [rad, rad, rad/s, rad/s].
    taus : array of N floats
        Torque [N.m] held over each communication step (:func:`held_torques`).
    start, step : float
        Start time and communication step [s].

    Returns
    -------
    pandas.DataFrame
        Columns ``time`` [s] and the outputs ``theta1 theta2 omega1 omega2``.
    """
    try:
        from scipy.integrate import solve_ivp
    except ImportError as exc:
        raise BundleError("the reference needs scipy (pip install -e '.[test]')") from exc

    n = len(taus)
    states = np.empty((n + 1, len(OUTPUT_NAMES)))
    states[0] = x0
    for k, tau in enumerate(taus):
        t0, t1 = start + k * step, start + (k + 1) * step
        # Restarting at every communication point puts the torque jumps on
        # step boundaries of the integrator: no error control across a jump.
        sol = solve_ivp(lambda _t, y, tau=float(tau): dynamics(y, tau, params),
                        (t0, t1), states[k], method="DOP853",
                        rtol=REFERENCE_RTOL, atol=REFERENCE_ATOL)
        if not sol.success:
            raise BundleError(f"reference integration failed on [{t0:g}, {t1:g}] s: "
                              f"{sol.message}")
        states[k + 1] = sol.y[:, -1]
    times = [_file_time(start + k * step) for k in range(n + 1)]
    frame = pd.DataFrame(states, columns=list(OUTPUT_NAMES))
    frame.insert(0, "time", times)
    return frame


# -- layout and files ----------------------------------------------------------

def generation_tool(model_description) -> tuple[str, str]:
    """(tool, version) of the FMU's ``generationTool``, e.g. ("PythonFMU", "0.7.0")."""
    text = (model_description.generationTool or "").strip()
    tool, _, version = text.rpartition(" ")
    if not tool or not version or not version[0].isdigit():
        raise BundleError(f"generationTool {text!r} does not read '<tool> <version>'")
    return tool.replace(" ", "_"), version


def bundle_path(out: Path, platform: str, tool: str, version: str, model: str) -> Path:
    """``out/fmus/<fmiVersion>/<cs>/<platform>/<tool>/<version>/<model>`` (rules 9.1.5)."""
    return Path(out) / "fmus" / FMI_VERSION / FMI_TYPE / platform / tool / version / model


def opt_text(start: float = START_TIME, stop: float = STOP_TIME, step: float = STEP_SIZE,
             rel_tol: float = REFERENCE_RTOL) -> str:
    """Content of ``_ref.opt``: the four required elements of rules 9.1.4."""
    values = dict(zip(_OPT_KEYS, (start, stop, step, rel_tol)))
    return "".join(f"{key}, {float(value)!r}\n" for key, value in values.items())


def readme_text(md, tool: str, version: str, platform: str, params: PendulumParameters,
                x0: PendulumState) -> str:
    """The bundle's README.md."""
    model = md.modelName
    plant = ", ".join(f"{n} = {getattr(params, n):g} {parameter_info(n)['unit']}"
                      for n in parameter_names())
    state = ", ".join(f"{n}(0) = {v:g} {STATE_INFO[n][0]}" for n, v in zip(OUTPUT_NAMES, x0))
    steps = "; ".join(f"{tau:g} N.m from {t:g} s" for t, tau in TORQUE_STEPS)
    outputs = ", ".join(f"`{n}` [{STATE_INFO[n][0]}]" for n in OUTPUT_NAMES)
    return f"""## {model} FMU

### Model info

|Model Name|{model}|
|-|-|
|Description|{md.description}|
|FMI Version|{md.fmiVersion}|
|FMI Type|Co-Simulation|
|Platform|{platform}|
|Generation Tool|{tool} {version}|

The damped Furuta (rotary inverted) pendulum of "Angular Position Control of Furuta
Pendulum with an Intelligent Sliding Modes Approach", torque `tau` [N.m] on the base,
integrated inside the FMU with classic RK4 at 200 Hz. The torque is held over each
communication step (`canInterpolateInputs="false"`).

The FMU is a pythonfmu FMU: its binary runs the model in a Python 3 interpreter of
the host process (see the project's README for the set-up in non-Python tools).

### Experiment

- `{model}_ref.opt`: StartTime {START_TIME:g} s, StopTime {STOP_TIME:g} s,
  StepSize {STEP_SIZE:g} s (communication step), RelTol {REFERENCE_RTOL:g}
  (tolerance of the reference solver; the FMU itself has a fixed step and ignores it).
- Start values: the FMU's defaults ({plant}; {state}).
- `{model}_in.csv`: `tau` is a staircase, {steps}. Each jump is a repeated time
  stamp and lies on the communication grid, so every importer stepping at
  {STEP_SIZE:g} s (or any step that divides 1 s) feeds the FMU the same torque.
- `{model}_ref.csv`: {outputs} at every communication point.

### How the reference was made

Not with the FMU: `scipy.integrate.solve_ivp` (DOP853, rtol {REFERENCE_RTOL:g},
atol {REFERENCE_ATOL:g}) on the model's equations of motion (`furuta_model.dynamics`
of the project), restarted at every communication point with the torque that the
importer holds over the step. The FMU's RK4 differs from it by its truncation
error, below 1e-4 of each signal's range.

### Check

`python -m cosim.crosscheck --check <this folder>` (in the project) simulates the
FMU with fmpy from `{model}_in.csv` and `{model}_ref.opt`, as `python -m
fmpy.cross_check --simulate` does, and compares with fmpy's `validate_result`:
no sample of any output may leave the band.
"""


def _write_text(path: Path, text: str) -> None:
    path.write_text(text, encoding="utf-8", newline="\n")


def write_bundle_files(model_dir: Path, fmu: Path, md, platform: str, tool: str,
                       version: str) -> None:
    """Write the five files of the bundle into ``model_dir`` (which must exist)."""
    model = md.modelName
    params, x0 = plant_from_start_values(md)
    taus = held_torques()
    shutil.copyfile(fmu, model_dir / f"{model}.fmu")
    write_csv(input_table(), model_dir / f"{model}_in.csv")
    write_csv(reference_solution(params, x0, taus), model_dir / f"{model}_ref.csv")
    _write_text(model_dir / f"{model}_ref.opt", opt_text())
    _write_text(model_dir / "README.md", readme_text(md, tool, version, platform, params, x0))


# -- the check -----------------------------------------------------------------

@dataclass
class RunCheck:
    """One simulation of the bundle and its comparison with the reference.

    Attributes
    ----------
    label : str
        How the FMU was simulated.
    outlier_fraction : float
        fmpy's ``validate_result``: the largest fraction of samples of one
        output outside the band around the reference (0 = all inside).
    max_deviation : dict
        max |FMU - reference| per output on the reference's time grid
        [rad or rad/s]; empty when the run's grid is not the reference's.
    relative_deviation : dict
        The same divided by the output's range in the reference [-].
    """

    label: str
    outlier_fraction: float
    max_deviation: dict = field(default_factory=dict)
    relative_deviation: dict = field(default_factory=dict)


@dataclass
class Verdict:
    """Result of :func:`check_bundle`: passed when ``problems`` is empty."""

    model_dir: Path
    problems: list = field(default_factory=list)
    runs: list = field(default_factory=list)
    #: False when :func:`build_bundle` did not install the failing bundle.
    installed: bool = True

    @property
    def passed(self) -> bool:
        return not self.problems

    def summary(self) -> str:
        """Lines for the terminal: the runs' numbers, then PASSED or the problems."""
        lines = []
        for run in self.runs:
            dev = ", ".join(f"{n} {d:.2e} {STATE_INFO[n][0]} ({self.relative(run, n):.1e})"
                            for n, d in run.max_deviation.items())
            lines.append(f"{run.label}: validate_result outliers "
                         f"{100 * run.outlier_fraction:.1f} %"
                         + (f"; max |FMU - ref| (/ range): {dev}" if dev else ""))
        if self.passed:
            lines.append(f"cross-check bundle PASSED: {self.model_dir}")
        else:
            lines += [f"FAIL: {p}" for p in self.problems]
            lines.append(f"cross-check bundle FAILED ({len(self.problems)} problem"
                         f"{'s' if len(self.problems) > 1 else ''}): {self.model_dir}"
                         + ("" if self.installed else " (not written)"))
        return "\n".join(lines)

    @staticmethod
    def relative(run: RunCheck, name: str) -> float:
        return run.relative_deviation.get(name, float("nan"))


def check_csv_conventions(path: Path, columns: tuple[str, ...]) -> list[str]:
    """Problems of ``path`` against the CSV rules (Appendix B); [] if none.

    Parameters
    ----------
    path : Path
    columns : tuple of str
        The exact column names expected after ``time``.
    """
    path = Path(path)
    if not path.is_file():
        return [f"{path.name} is missing"]
    problems = []
    if path.stat().st_size > _MAX_CSV_BYTES:
        problems.append(f"{path.name} is larger than 1 MB")
    lines = path.read_text(encoding="utf-8").splitlines()
    if len(lines) < 3:
        return problems + [f"{path.name} needs a header and at least two rows"]
    expected = ",".join(f'"{c}"' for c in ("time", *columns))
    if lines[0] != expected:
        problems.append(f"{path.name}: header {lines[0]!r}, expected {expected!r}")
    times = []
    for i, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        if len(cells) != len(columns) + 1 or not all(_NUMBER.fullmatch(c) for c in cells):
            problems.append(f"{path.name} line {i}: not {len(columns) + 1} plain numbers: "
                            f"{line!r}")
            break
        times.append(float(cells[0]))
    if any(b < a for a, b in zip(times, times[1:])):
        problems.append(f"{path.name}: time is not monotonically increasing")
    return problems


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


def _deviation(result, reference) -> tuple[dict, dict]:
    t_res, t_ref = result["time"], reference["time"]
    if len(t_res) != len(t_ref) or np.any(
            np.abs(t_res - t_ref) > _GRID_TOLERANCE * np.maximum(1.0, np.abs(t_ref))):
        return {}, {}
    absolute, relative = {}, {}
    for name in reference.dtype.names[1:]:
        y_ref = np.asarray(reference[name], dtype=float)
        span = float(np.ptp(y_ref)) or max(1.0, float(np.max(np.abs(y_ref))))
        absolute[name] = float(np.max(np.abs(np.asarray(result[name], dtype=float) - y_ref)))
        relative[name] = absolute[name] / span
    return absolute, relative


def check_bundle(model_dir: Path) -> Verdict:
    """Check a bundle as the FMI cross-check would, plus this project's accuracy bound.

    1. fmpy's ``validate_test_fmu`` (what the cross-check's CI runs on the
       ``fmus/`` tree: sizes, modelDescription, FMI version and type against
       the path, ``_ref.opt``, CSVs), the path (tool and version of the
       FMU's generationTool) and the CSV rules (:func:`check_csv_conventions`);
    2. the FMU simulated with ``_in.csv`` as ``_ref.opt`` says and as
       ``fmpy.cross_check`` does; fmpy's ``validate_result`` against
       ``_ref.csv`` must find no outlier (:data:`MAX_OUTLIER_FRACTION`);
    3. on the ``_ref.opt`` run: max |FMU - reference| / range per output
       <= :data:`MAX_RELATIVE_DEVIATION`.

    Parameters
    ----------
    model_dir : Path
        ``.../fmus/2.0/cs/<platform>/<tool>/<version>/<model>``.

    Returns
    -------
    Verdict
    """
    from fmpy import read_model_description, supported_platforms
    from fmpy import platform as host_platform
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
    from fmpy.util import read_csv, validate_result

    model_dir = Path(model_dir)
    verdict = Verdict(model_dir)
    problems = verdict.problems
    model = model_dir.name
    fmu = model_dir / f"{model}.fmu"
    if not fmu.is_file():
        problems.append(f"{fmu.name} is missing in {model_dir}")
        return verdict
    try:
        md = read_model_description(str(fmu), validate=False)
    except Exception as exc:  # fmpy raises bare Exception for a bad archive
        problems.append(f"cannot read {fmu}: {exc}")
        return verdict

    # 1. layout, files and conventions
    segments = model_dir.resolve().parts
    if len(segments) < 7 or segments[-7] != "fmus":
        problems.append("the folder is not fmus/<fmiVersion>/<type>/<platform>/<tool>/"
                        "<version>/<model>")
    else:
        try:
            tool_version = generation_tool(md)
        except BundleError as exc:
            problems.append(str(exc))
        else:
            if tuple(segments[-3:-1]) != tool_version:
                problems.append(f"path says tool {'/'.join(segments[-3:-1])}, the FMU's "
                                f"generationTool says {'/'.join(tool_version)}")
        if segments[-4] not in supported_platforms(str(fmu)):
            problems.append(f"the FMU has no binary for platform {segments[-4]}")
        elif segments[-4] != host_platform:
            problems.append(f"platform {segments[-4]} cannot be simulated on this "
                            f"{host_platform} host")
    problems += validate_test_fmu(str(model_dir))
    if model != md.modelName:
        problems.append(f"folder {model} is not the FMU's modelName {md.modelName}")
    if not (model_dir / "README.md").is_file():
        problems.append("README.md is missing")
    inputs = tuple(v.name for v in md.modelVariables if v.causality == "input")
    outputs = tuple(v.name for v in md.modelVariables if v.causality == "output")
    problems += check_csv_conventions(model_dir / f"{model}_in.csv", inputs)
    problems += check_csv_conventions(model_dir / f"{model}_ref.csv", outputs)
    opts, opt_problems = _read_opt(model_dir / f"{model}_ref.opt")
    problems += opt_problems
    if problems:
        return verdict
    reference = read_csv(str(model_dir / f"{model}_ref.csv"), variable_names=list(outputs))
    t_ref = reference["time"]
    for key, t in (("StartTime", t_ref[0]), ("StopTime", t_ref[-1])):
        if abs(t - opts[key]) > _GRID_TOLERANCE * max(1.0, abs(opts[key])):
            problems.append(f"{model}_ref.csv runs from {t_ref[0]!r} to {t_ref[-1]!r} s, "
                            f"_ref.opt says {key} {opts[key]!r} s")
            return verdict

    # 2. and 3. simulation and comparison
    for how, label in RUN_LABELS.items():
        try:
            result = simulate_bundle(model_dir, how)
        except BundleError as exc:
            problems.append(str(exc))
            continue
        fraction = float(validate_result(result, reference, stop_time=opts["StopTime"]))
        run = RunCheck(label, fraction)
        verdict.runs.append(run)
        if fraction > MAX_OUTLIER_FRACTION:
            # validate_result reports the worst fraction only; name the outputs.
            worst = [n for n in result.dtype.names[1:]
                     if validate_result(result[["time", n]], reference) > MAX_OUTLIER_FRACTION]
            problems.append(f"simulated {label}: validate_result finds "
                            f"{100 * fraction:.1f} % of the samples outside the band "
                            f"around {model}_ref.csv ({', '.join(worst)})")
        if how != "opt":
            continue
        run.max_deviation, run.relative_deviation = _deviation(result, reference)
        if not run.max_deviation:
            problems.append(f"simulated {label}: the result's time grid is not the "
                            f"reference's")
        for name, rel in run.relative_deviation.items():
            if not rel <= MAX_RELATIVE_DEVIATION:
                problems.append(
                    f"simulated {label}: {name} deviates from {model}_ref.csv by "
                    f"{run.max_deviation[name]:.3g} {STATE_INFO.get(name, ('',))[0]} = "
                    f"{rel:.2e} of its range (bound {MAX_RELATIVE_DEVIATION:g})")
    return verdict


# -- writing the bundle ----------------------------------------------------------

def build_bundle(fmu: Path, out: Path) -> Verdict:
    """Write the bundle of ``fmu`` under ``out`` and check it.

    The bundle is assembled and checked in a temporary folder under ``out``
    and moved into place only if it passes, so the destination never holds a
    half-written or failing bundle; on failure an older bundle there is
    removed too, because it belongs to another FMU.

    Returns
    -------
    Verdict
        Its ``model_dir`` is the final folder.
    """
    from fmpy import platform as host_platform
    from fmpy import read_model_description, supported_platforms

    fmu, out = Path(fmu), Path(out)
    if not fmu.is_file():
        raise BundleError(f"FMU not found: {fmu} (build it with 'make fmu')")
    try:
        md = read_model_description(str(fmu), validate=False)
        platforms = supported_platforms(str(fmu))
    except Exception as exc:  # fmpy raises bare Exception for a bad archive
        raise BundleError(f"cannot read {fmu}: {exc}") from exc
    if md.fmiVersion != FMI_VERSION or md.coSimulation is None:
        raise BundleError(f"{fmu} is not an FMI {FMI_VERSION} Co-Simulation FMU")
    if host_platform not in platforms:
        raise BundleError(f"{fmu} has no binary for this platform ({host_platform})")
    tool, version = generation_tool(md)
    final = bundle_path(out, host_platform, tool, version, md.modelName)
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(dir=out, prefix=".staging-"))
    except OSError as exc:
        raise BundleError(f"cannot write under {out}: {exc.strerror}") from exc
    try:
        staged = bundle_path(staging, host_platform, tool, version, md.modelName)
        try:
            staged.mkdir(parents=True)
            write_bundle_files(staged, fmu, md, host_platform, tool, version)
        except OSError as exc:
            raise BundleError(f"cannot write the bundle under {out}: {exc}") from exc
        verdict = check_bundle(staged)
        try:
            if final.exists():
                final.rename(staging / "previous")
            if verdict.passed:
                staged.rename(final)
        except OSError as exc:
            raise BundleError(f"cannot move the bundle to {final}: {exc}") from exc
        verdict.model_dir, verdict.installed = final, verdict.passed
        return verdict
    finally:
        shutil.rmtree(staging, ignore_errors=True)


# -- command line ---------------------------------------------------------------

class UsageError(ValueError):
    """Bad command-line input."""


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2."""

    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m cosim.crosscheck",
                     description="Write the FMI cross-check bundle of the plant FMU and "
                                 "check it as the cross-check does.")
    parser.add_argument("--fmu", type=Path, default=DEFAULT_FMU,
                        help=f"plant FMU (default {DEFAULT_FMU})")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help=f"root of the fmus/ tree (default {DEFAULT_OUT})")
    parser.add_argument("--check", type=Path, metavar="MODEL_DIR",
                        help="only check an existing bundle folder "
                             "(.../fmus/2.0/cs/<platform>/<tool>/<version>/<model>)")
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        if args.check is not None:
            if not args.check.is_dir():
                raise UsageError(f"bundle folder not found: {args.check}")
            verdict = check_bundle(args.check)
        else:
            verdict = build_bundle(args.fmu, args.out)
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BundleError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAIL
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    print(verdict.summary(), file=sys.stdout if verdict.passed else sys.stderr)
    return EXIT_PASS if verdict.passed else EXIT_FAIL


if __name__ == "__main__":
    sys.exit(main())
