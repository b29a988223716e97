"""FMI cross-check bundle of the plant FMU: ``python -m fmu_src.packaging.crosscheck``.

May import what the build steps may: fmpy (the importer), scipy, furuta_model, cosim.results.

Writes the exporter's part of the FMI cross-check for ``FurutaPendulum.fmu``
and checks it the way the cross-check does (FMI Cross-Check Rules 4.1 and
fmpy's cross-check code).  One module per job, imported one way:

=============  ====================================================================
``reference``  the experiment (torque staircase) and its reference, without the FMU
``simulate``   the FMU simulated with fmpy, as ``_ref.opt`` says and as fmpy does
``check``      the bundle checked: layout, CSV rules, simulations, :class:`Verdict`
``bundle``     the bundle written, checked aside and moved into place
``cli``        the command line and its exit status
=============  ====================================================================
"""

from .bundle import build_bundle, opt_text, readme_text, write_bundle_files
from .check import (
    FMI_TYPE,
    FMI_TYPES,
    FMI_VERSION,
    MAX_OUTLIER_FRACTION,
    MAX_RELATIVE_DEVIATION,
    RunCheck,
    Verdict,
    bundle_path,
    check_bundle,
    check_csv_conventions,
    generation_tool,
)
from .cli import DEFAULT_FMU, DEFAULT_OUT, EXIT_FAIL, EXIT_PASS, EXIT_USAGE, UsageError, main
from .reference import (
    INPUT_NAMES,
    OUTPUT_NAMES,
    REFERENCE_ATOL,
    REFERENCE_RTOL,
    START_TIME,
    STEP_SIZE,
    STOP_TIME,
    TORQUE_STEPS,
    BundleError,
    grid_index,
    held_torques,
    input_table,
    plant_from_start_values,
    reference_solution,
    step_count,
)
from .simulate import RUN_LABELS, simulate_bundle

__all__ = [
    "DEFAULT_FMU",
    "DEFAULT_OUT",
    "EXIT_FAIL",
    "EXIT_PASS",
    "EXIT_USAGE",
    "FMI_TYPE",
    "FMI_TYPES",
    "FMI_VERSION",
    "INPUT_NAMES",
    "MAX_OUTLIER_FRACTION",
    "MAX_RELATIVE_DEVIATION",
    "OUTPUT_NAMES",
    "REFERENCE_ATOL",
    "REFERENCE_RTOL",
    "RUN_LABELS",
    "START_TIME",
    "STEP_SIZE",
    "STOP_TIME",
    "TORQUE_STEPS",
    "BundleError",
    "RunCheck",
    "UsageError",
    "Verdict",
    "build_bundle",
    "bundle_path",
    "check_bundle",
    "check_csv_conventions",
    "generation_tool",
    "grid_index",
    "held_torques",
    "input_table",
    "main",
    "opt_text",
    "plant_from_start_values",
    "readme_text",
    "reference_solution",
    "simulate_bundle",
    "step_count",
    "write_bundle_files",
]
