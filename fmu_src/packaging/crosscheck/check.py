"""The check of a cross-check bundle: layout, CSV rules, simulation, and its verdict.

The check (:func:`check_bundle`) simulates twice: as ``_ref.opt`` says
(``output_interval = StepSize``) and exactly as ``fmpy.cross_check`` does
(:mod:`.simulate` says why these differ), and needs both to pass.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from furuta_fmus.FurutaPendulum import TABLE
from furuta_model import same_time

from .reference import BundleError
from .simulate import RUN_LABELS, _read_opt, simulate_bundle

#: Default FMI version and type of a bundle (the FMI 2.0 plant); the FMI 3.0
#: plant gives a ``3.0/cs`` and a ``3.0/me`` bundle (:data:`FMI_TYPES`).
FMI_VERSION = "2.0"
FMI_TYPE = "cs"
#: The folder names of rules 9.1.5 for the two interfaces.
FMI_TYPES = ("cs", "me")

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

# Rule of Appendix B: no CSV file larger than 1 MB.
_MAX_CSV_BYTES = 1_000_000
# A plain number of Appendix B: a C floating point literal without suffix.
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def generation_tool(model_description) -> tuple[str, str]:
    """(tool, version) of the FMU's ``generationTool``, e.g. ("PythonFMU", "0.7.0")."""
    text = (model_description.generationTool or "").strip()
    tool, _, version = text.rpartition(" ")
    if not tool or not version or not version[0].isdigit():
        raise BundleError(f"generationTool {text!r} does not read '<tool> <version>'")
    return tool.replace(" ", "_"), version


def bundle_path(
    out: Path,
    platform: str,
    tool: str,
    version: str,
    model: str,
    fmi_version: str = FMI_VERSION,
    fmi_type: str = FMI_TYPE,
) -> Path:
    """``out/fmus/<fmiVersion>/<cs|me>/<platform>/<tool>/<version>/<model>`` (rules 9.1.5)."""
    return Path(out) / "fmus" / fmi_version / fmi_type / platform / tool / version / model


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
            dev = ", ".join(
                f"{n} {d:.2e} {TABLE[n].unit} ({self.relative(run, n):.1e})"
                for n, d in run.max_deviation.items()
            )
            lines.append(
                f"{run.label}: validate_result outliers "
                f"{100 * run.outlier_fraction:.1f} %"
                + (f"; max |FMU - ref| (/ range): {dev}" if dev else "")
            )
        if self.passed:
            lines.append(f"cross-check bundle PASSED: {self.model_dir}")
        else:
            lines += [f"FAIL: {p}" for p in self.problems]
            lines.append(
                f"cross-check bundle FAILED ({len(self.problems)} problem"
                f"{'s' if len(self.problems) > 1 else ''}): {self.model_dir}"
                + ("" if self.installed else " (not written)")
            )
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
            problems.append(f"{path.name} line {i}: not {len(columns) + 1} plain numbers: {line!r}")
            break
        times.append(float(cells[0]))
    if any(b < a for a, b in zip(times, times[1:])):
        problems.append(f"{path.name}: time is not monotonically increasing")
    return problems


def feedthrough_outputs(model_description) -> set[str]:
    """The outputs that depend directly on an input (their dependencies name one)."""
    inputs = {v.name for v in model_description.modelVariables if v.causality == "input"}
    return {
        u.variable.name
        for u in model_description.outputs
        if any(d.name in inputs for d in (u.dependencies or ()))
    }


def _deviation(result, reference, jumps=(), feedthrough=()) -> tuple[dict, dict]:
    """max |result - reference| and its fraction of the range, per output.

    At an input's jump (``jumps`` [s]) an output of direct feedthrough
    (``feedthrough``) has two values, before and after it, and an importer
    samples either (fmpy: the one before in Co-Simulation, after in Model
    Exchange): those rows are left out for those outputs.
    """
    t_res, t_ref = result["time"], reference["time"]
    if len(t_res) != len(t_ref) or not all(map(same_time, t_res.tolist(), t_ref.tolist())):
        return {}, {}
    at_jump = np.zeros(len(t_ref), dtype=bool)
    for t in jumps:
        at_jump |= np.array([same_time(r, t) for r in t_ref.tolist()], dtype=bool)
    absolute, relative = {}, {}
    for name in reference.dtype.names[1:]:
        keep = ~at_jump if name in feedthrough else np.ones(len(t_ref), dtype=bool)
        y_ref = np.asarray(reference[name], dtype=float)
        span = float(np.ptp(y_ref)) or max(1.0, float(np.max(np.abs(y_ref))))
        error = np.abs(np.asarray(result[name], dtype=float) - y_ref)[keep]
        absolute[name] = float(np.max(error))
        relative[name] = absolute[name] / span
    return absolute, relative


def _jump_times(path: Path) -> list[float]:
    """The times an input CSV repeats: where its signals jump (Appendix B)."""
    times = [float(line.split(",")[0]) for line in path.read_text().splitlines()[1:] if line]
    return sorted({a for a, b in zip(times, times[1:]) if a == b})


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
       <= :data:`MAX_RELATIVE_DEVIATION` (an output of direct feedthrough is
       not compared at the input's jumps, where it has two values).

    Parameters
    ----------
    model_dir : Path
        ``.../fmus/<2.0|3.0>/<cs|me>/<platform>/<tool>/<version>/<model>``; the
        type folder says which interface is simulated.

    Returns
    -------
    Verdict
    """
    from fmpy import platform as host_platform
    from fmpy import read_model_description, supported_platforms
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
    fmi_type = FMI_TYPE
    if len(segments) < 7 or segments[-7] != "fmus":
        problems.append(
            "the folder is not fmus/<fmiVersion>/<type>/<platform>/<tool>/<version>/<model>"
        )
    elif segments[-5] not in FMI_TYPES:
        problems.append(f"type folder {segments[-5]!r} is not one of {', '.join(FMI_TYPES)}")
    else:
        fmi_type = segments[-5]
        try:
            tool_version = generation_tool(md)
        except BundleError as exc:
            problems.append(str(exc))
        else:
            if tuple(segments[-3:-1]) != tool_version:
                problems.append(
                    f"path says tool {'/'.join(segments[-3:-1])}, the FMU's "
                    f"generationTool says {'/'.join(tool_version)}"
                )
        if segments[-4] not in supported_platforms(str(fmu)):
            problems.append(f"the FMU has no binary for platform {segments[-4]}")
        elif segments[-4] != host_platform:
            problems.append(
                f"platform {segments[-4]} cannot be simulated on this {host_platform} host"
            )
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
        if not same_time(t, opts[key]):
            problems.append(
                f"{model}_ref.csv runs from {t_ref[0]!r} to {t_ref[-1]!r} s, "
                f"_ref.opt says {key} {opts[key]!r} s"
            )
            return verdict

    # 2. and 3. simulation and comparison
    for how, label in RUN_LABELS.items():
        try:
            result = simulate_bundle(model_dir, how, fmi_type=fmi_type)
        except BundleError as exc:
            problems.append(str(exc))
            continue
        fraction = float(validate_result(result, reference, stop_time=opts["StopTime"]))
        run = RunCheck(label, fraction)
        verdict.runs.append(run)
        if fraction > MAX_OUTLIER_FRACTION:
            # validate_result reports the worst fraction only; name the outputs.
            worst = [
                n
                for n in result.dtype.names[1:]
                if validate_result(result[["time", n]], reference) > MAX_OUTLIER_FRACTION
            ]
            problems.append(
                f"simulated {label}: validate_result finds "
                f"{100 * fraction:.1f} % of the samples outside the band "
                f"around {model}_ref.csv ({', '.join(worst)})"
            )
        if how != "opt":
            continue
        run.max_deviation, run.relative_deviation = _deviation(
            result, reference, _jump_times(model_dir / f"{model}_in.csv"), feedthrough_outputs(md)
        )
        if not run.max_deviation:
            problems.append(f"simulated {label}: the result's time grid is not the reference's")
        for name, rel in run.relative_deviation.items():
            if not rel <= MAX_RELATIVE_DEVIATION:
                problems.append(
                    f"simulated {label}: {name} deviates from {model}_ref.csv by "
                    f"{run.max_deviation[name]:.3g} {TABLE[name].unit if name in TABLE else ''} = "
                    f"{rel:.2e} of its range (bound {MAX_RELATIVE_DEVIATION:g})"
                )
    return verdict
