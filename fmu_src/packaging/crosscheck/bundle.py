"""Writing the cross-check bundle of the plant FMU: its five files, assembled and checked aside.

Writes the exporter's part of the FMI cross-check for ``FurutaPendulum.fmu``
and checks it the way the cross-check does.  Conventions are those of the FMI
Cross-Check Rules 4.1 (``FMI-CROSS-CHECK-RULES.md`` of modelica/fmi-cross-check,
Sec. 9.1.4 "Files to submit", 9.1.5 "Directory Structure", Appendix B "CSV
Rules") and of fmpy's cross-check code (``fmpy.cross_check``, ``fmpy.util``)::

    <out>/fmus/<2.0|3.0>/<cs|me>/<platform>/<tool>/<version>/FurutaPendulum/
        FurutaPendulum.fmu        the FMU, copied byte for byte
        FurutaPendulum_in.csv     the input tau(t) [N.m]
        FurutaPendulum_ref.csv    reference outputs at every communication point
        FurutaPendulum_ref.opt    StartTime, StopTime, StepSize, RelTol
        README.md                 what the bundle is and how it was made

``<tool>/<version>`` come from the FMU's ``generationTool`` ("PythonFMU 0.7.0",
"PythonFMU3 0.3.4"), ``<platform>`` is fmpy's name of this host's platform
(``linux64`` here, also for FMI 3.0, whose binary folder is ``x86_64-linux``:
fmpy's cross-check tools know the FMI 2.0 names only).  The FMI version is the
FMU's; the type (``cs`` or ``me``) is chosen, so the FMI 3.0 plant, which has
both interfaces, gives two bundles.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from furuta_model import (
    STATE_INFO,
    PendulumParameters,
    PendulumState,
    parameter_info,
    parameter_names,
)

from cosim.results import write_csv

from .check import FMI_TYPE, FMI_TYPES, Verdict, bundle_path, check_bundle, generation_tool
from .reference import (
    OUTPUT_NAMES,
    REFERENCE_ATOL,
    REFERENCE_RTOL,
    START_TIME,
    STATE_NAMES,
    STEP_SIZE,
    STOP_TIME,
    TABLE,
    TORQUE_STEPS,
    BundleError,
    held_torques,
    input_table,
    plant_from_start_values,
    reference_solution,
)

_OPT_KEYS = ("StartTime", "StopTime", "StepSize", "RelTol")


def opt_text(
    start: float = START_TIME,
    stop: float = STOP_TIME,
    step: float = STEP_SIZE,
    rel_tol: float = REFERENCE_RTOL,
) -> str:
    """Content of ``_ref.opt``: the four required elements of rules 9.1.4."""
    values = dict(zip(_OPT_KEYS, (start, stop, step, rel_tol)))
    return "".join(f"{key}, {float(value)!r}\n" for key, value in values.items())


_TYPE_NAMES = {"cs": "Co-Simulation", "me": "Model Exchange"}
_INTEGRATION = {
    "cs": "integrated inside the FMU with classic RK4 at 200 Hz. The torque is held over each\n"
    'communication step (`canInterpolateInputs="false"`).',
    "me": "integrated by the importer's solver (Model Exchange: continuous states `theta1\n"
    "theta2 omega1 omega2`, no event indicators). The torque is piecewise constant\n"
    "between the jumps of the input file.",
}


def readme_text(
    md,
    tool: str,
    version: str,
    platform: str,
    params: PendulumParameters,
    x0: PendulumState,
    fmi_type: str = FMI_TYPE,
) -> str:
    """The bundle's README.md."""
    model = md.modelName
    fmu_kind = "pythonfmu3" if md.fmiVersion.startswith("3.") else "pythonfmu"
    if tool.startswith("furuta-smc-ann"):  # the native edition: C, no interpreter
        kind = (
            "The FMU is the project's native edition: C generated from the model's Python,\n"
            "compiled for every platform (its sources are in the FMU); it needs no Python."
        )
    else:
        kind = (
            f"The FMU is a {fmu_kind} FMU: its binary runs the model in a Python 3 "
            "interpreter of\nthe host process (see the project's README for the set-up "
            "in non-Python tools)."
        )
    solver = (
        "the FMU itself has a fixed step and ignores it"
        if fmi_type == "cs"
        else "the importer's solver should use it"
    )
    plant = ", ".join(
        f"{n} = {getattr(params, n):g} {parameter_info(n)['unit']}" for n in parameter_names()
    )
    state = ", ".join(f"{n}(0) = {v:g} {STATE_INFO[n][0]}" for n, v in zip(STATE_NAMES, x0))
    steps = "; ".join(f"{tau:g} N.m from {t:g} s" for t, tau in TORQUE_STEPS)
    outputs = ", ".join(f"`{n}` [{TABLE[n].unit}]" for n in OUTPUT_NAMES)
    error = (
        "The FMU's RK4 differs from it by its truncation error, below 1e-4 of each signal's range."
        if fmi_type == "cs"
        else "Integrated with fmpy's CVode at RelTol, the FMU's equations differ from "
        "it by the solver's error only."
    )
    return f"""## {model} FMU

### Model info

|Model Name|{model}|
|-|-|
|Description|{md.description}|
|FMI Version|{md.fmiVersion}|
|FMI Type|{_TYPE_NAMES[fmi_type]}|
|Platform|{platform}|
|Generation Tool|{tool} {version}|

The damped Furuta (rotary inverted) pendulum of "Angular Position Control of Furuta
Pendulum with an Intelligent Sliding Modes Approach", torque `tau` [N.m] on the base,
{_INTEGRATION[fmi_type]}

{kind}

### Experiment

- `{model}_ref.opt`: StartTime {START_TIME:g} s, StopTime {STOP_TIME:g} s,
  StepSize {STEP_SIZE:g} s (communication step), RelTol {REFERENCE_RTOL:g}
  (tolerance of the reference solver; {solver}).
- Start values: the FMU's defaults ({plant}; {state}).
- `{model}_in.csv`: `tau` is a staircase, {steps}. Each jump is a repeated time
  stamp and lies on the communication grid, so every importer stepping at
  {STEP_SIZE:g} s (or any step that divides 1 s) feeds the FMU the same torque.
- `{model}_ref.csv`: {outputs} at every communication point.

### How the reference was made

Not with the FMU: `scipy.integrate.solve_ivp` (DOP853, rtol {REFERENCE_RTOL:g},
atol {REFERENCE_ATOL:g}) on the model's equations of motion (`furuta_model.dynamics`
of the project), restarted at every communication point with the torque that the
importer holds over the step. {error}

### Check

`python -m fmu_src.packaging.crosscheck --check <this folder>` (in the project)
simulates the FMU with fmpy from `{model}_in.csv` and `{model}_ref.opt`, as
`python -m fmpy.cross_check --simulate` does, and compares with fmpy's
`validate_result`: no sample of any output may leave the band.
"""


def _write_text(path: Path, text: str) -> None:
    path.write_text(text, encoding="utf-8", newline="\n")


def write_bundle_files(
    model_dir: Path, fmu: Path, md, platform: str, tool: str, version: str, fmi_type: str = FMI_TYPE
) -> None:
    """Write the five files of the bundle into ``model_dir`` (which must exist)."""
    model = md.modelName
    params, x0 = plant_from_start_values(md)
    taus = held_torques()
    shutil.copyfile(fmu, model_dir / f"{model}.fmu")
    write_csv(input_table(), model_dir / f"{model}_in.csv")
    write_csv(reference_solution(params, x0, taus), model_dir / f"{model}_ref.csv")
    _write_text(model_dir / f"{model}_ref.opt", opt_text())
    _write_text(
        model_dir / "README.md", readme_text(md, tool, version, platform, params, x0, fmi_type)
    )


# -- writing the bundle ----------------------------------------------------------


def build_bundle(fmu: Path, out: Path, fmi_type: str = FMI_TYPE) -> Verdict:
    """Write the bundle of ``fmu`` (FMI 2.0 or 3.0) for the interface ``fmi_type`` under ``out``
    and check it.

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
        raise BundleError(f"FMU not found: {fmu}")
    try:
        md = read_model_description(str(fmu), validate=False)
        platforms = supported_platforms(str(fmu))
    except Exception as exc:  # fmpy raises bare Exception for a bad archive
        raise BundleError(f"cannot read {fmu}: {exc}") from exc
    if fmi_type not in FMI_TYPES:
        raise BundleError(f"unknown FMI type {fmi_type!r}; known: {', '.join(FMI_TYPES)}")
    if md.fmiVersion not in ("2.0", "3.0"):
        raise BundleError(f"{fmu} is FMI {md.fmiVersion}, not 2.0 or 3.0")
    if (md.coSimulation if fmi_type == "cs" else md.modelExchange) is None:
        raise BundleError(f"{fmu} has no {_TYPE_NAMES[fmi_type]} interface")
    if host_platform not in platforms:
        raise BundleError(f"{fmu} has no binary for this platform ({host_platform})")
    tool, version = generation_tool(md)
    final = bundle_path(out, host_platform, tool, version, md.modelName, md.fmiVersion, fmi_type)
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(dir=out, prefix=".staging-"))
    except OSError as exc:
        raise BundleError(f"cannot write under {out}: {exc.strerror}") from exc
    try:
        staged = bundle_path(
            staging, host_platform, tool, version, md.modelName, md.fmiVersion, fmi_type
        )
        try:
            staged.mkdir(parents=True)
            write_bundle_files(staged, fmu, md, host_platform, tool, version, fmi_type)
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
