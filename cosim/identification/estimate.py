""":func:`identify`: from a recording to FIT.json, in the order that refuses before it writes."""

from __future__ import annotations

import os
import sys
import time as _time
import warnings
from pathlib import Path

from cosim.plant import FmuNotBuiltError, plant_fmu
from cosim.variables import INITIAL_STATE_NAMES

from .analysis import analyse, terms
from .fit import FitOptions, FitSettingError, Problem, fit_candidates
from .output import FORMAT, identifiability_warning, write_figure, write_fit
from .recording import ColumnMap, Recording, read_recording
from .simulate import Simulator


def _ratios(params, ident: dict) -> dict:
    """Where the data fixes only ratios: each undetermined parameter over the first one."""
    if not ident["only_ratios"]:
        return {}
    names = [n for n in ident["undetermined"] if n in params.__dataclass_fields__]
    ref = getattr(params, names[0])
    return {f"{n}/{names[0]}": getattr(params, n) / ref for n in names[1:]}


class IdentifiabilityWarning(UserWarning):
    """The recording does not determine some of the fitted parameters (the message names
    them and what to fix)."""


def _workers(workers) -> int:
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise FitSettingError(f"workers must be a whole number >= 1, got {workers!r}")
    return workers


def check_samples(recording: Recording, options: FitOptions) -> None:
    """FitSettingError unless the recording has more samples than the fit has unknowns."""
    unknowns = len(options.fit) + len(INITIAL_STATE_NAMES)
    if len(recording) <= unknowns:
        raise FitSettingError(
            f"{recording.source}: {len(recording)} samples, not more than the {unknowns} "
            f"unknowns ({len(options.fit)} parameters and the 4 initial states)"
        )


def plant_fmu_of(fmu) -> Path:
    """``fmu``, or the master's default plant FMU (the native edition,
    :func:`cosim.plant.plant_fmu`); FitSettingError if it is not there."""
    try:
        return plant_fmu(fmu)
    except FmuNotBuiltError as e:
        raise FitSettingError(str(e)) from None


def identify(
    data,
    fit=None,
    fix=None,
    *,
    start=None,
    columns=None,
    signs=None,
    offsets=None,
    fmu=None,
    out=None,
    figure=None,
    horizons=None,
    starts: int = 1,
    arm_sign: str = "both",
    seed: int = 0,
    workers: int | None = None,
    progress: bool = False,
) -> dict:
    """Fit the plant's parameters and initial state to a recording (``python -m cosim identify``).

    Parameters
    ----------
    data : path or Recording
        CSV with ``time``, ``theta1``, ``theta2`` and optionally ``tau``
        (:func:`cosim.identification.recording.read_recording`).
    fit : sequence of str, optional
        Parameters to estimate (default :data:`cosim.identification.fit.DEFAULT_FIT`).
    fix : dict, optional
        Fixed parameter values; the other parameters keep their defaults.
    start : dict, optional
        Starting values of fitted parameters.
    columns, signs, offsets : dict, optional
        The CSV's column names, signs and offsets by signal (:class:`ColumnMap`).
    fmu : path, optional
        Plant FMU (default: the native edition ``build/native/FurutaPendulum.fmu``).
    out, figure : path, optional
        Write FIT.json, and the figure (PNG), there.
    horizons, starts, arm_sign, seed
        See :class:`cosim.identification.fit.FitOptions`.
    workers : int, optional
        Processes for the fits (one per arm sign and start); default one per
        core; 1: all in this process.  The result does not depend on it.
    progress : bool
        Print each finished candidate fit on stderr.

    Returns
    -------
    dict
        The content of FIT.json: ``parameters`` (every plant parameter),
        ``standard_errors``, ``correlations``, ``initial_state``, ``rms`` [rad],
        ``arm_sign``, ``identifiability``, ``terms``, ``final``, ``options``.

    Warns
    -----
    IdentifiabilityWarning
        If the recording does not determine some fitted parameters (named).

    Raises
    ------
    RecordingError, FitSettingError, ParameterError, ResultFileError
        On bad input, before anything is written.
    """
    from cosim.results import check_writable

    mapping = ColumnMap(dict(columns or {}), dict(signs or {}), dict(offsets or {}))
    recording = data if isinstance(data, Recording) else read_recording(data, mapping)
    kwargs = {
        "fix": dict(fix or {}),
        "start": dict(start or {}),
        "starts": starts,
        "arm_sign": arm_sign,
        "seed": seed,
    }
    if fit is not None:
        kwargs["fit"] = tuple(fit)
    if horizons is not None:
        kwargs["horizons"] = tuple(horizons)
    options = FitOptions(**kwargs)
    check_samples(recording, options)
    n_workers = _workers(workers)
    path = plant_fmu_of(fmu)
    for target in (out, figure):
        if target is not None:
            check_writable(target)

    began = _time.perf_counter()
    report = None
    if progress:

        def report(c):
            print(
                f"  arm sign {c.arm_sign:+d}, start {c.start_index}: RMS theta1 "
                f"{c.rms['theta1']:.4f} theta2 {c.rms['theta2']:.4f} rad",
                file=sys.stderr,
            )

    candidates = fit_candidates(path, recording, options, n_workers, report)
    best = candidates[0]
    with Simulator(path) as sim:
        problem = Problem(sim, recording, options, best.arm_sign)
        ident = analyse(problem, best.z)
        params, x0 = problem.unpack(best.z)
        th1, th2, _ = sim.angles(params, x0, recording.time, problem.tau)
        runs = sum(c.nfev for c in candidates) + sim.runs
    elapsed = _time.perf_counter() - began

    by_sign = {}
    for c in candidates:
        key = f"{c.arm_sign:+d}"
        if key not in by_sign or c.cost < by_sign[key]["cost"]:
            by_sign[key] = {"cost": c.cost, **c.rms}
    result = {
        "format": FORMAT,
        "data": str(recording.source),
        "samples": len(recording),
        "time_span": [float(recording.time[0]), float(recording.time[-1])],
        "torque": bool(recording.excited),
        "parameters": {n: float(getattr(params, n)) for n in params.__dataclass_fields__},
        "fitted": list(options.fit),
        "standard_errors": {n: ident["standard_errors"][n] for n in options.fit},
        "correlations": ident["correlations"],
        "initial_state": {n: float(v) for n, v in zip(INITIAL_STATE_NAMES, x0)},
        "initial_state_standard_errors": {
            n: ident["standard_errors"][n] for n in INITIAL_STATE_NAMES
        },
        "rms": dict(best.rms),
        "converged": best.converged,
        "cost": best.cost,
        "arm_sign": {
            "chosen": best.arm_sign,
            "rms": {k: {"theta1": v["theta1"], "theta2": v["theta2"]} for k, v in by_sign.items()},
            "cost": {k: v["cost"] for k, v in by_sign.items()},
        },
        "identifiability": {
            **{
                k: ident[k]
                for k in (
                    "determined",
                    "undetermined",
                    "only_ratios",
                    "structural_scale",
                    "strongly_correlated",
                    "collinearity_index",
                    "singular_values",
                    "directions",
                    "residual_std",
                )
            },
            # the member of the scaled set held at its start value while fitting, or None
            "held": problem.held,
        },
        "terms": terms(params),
        "ratios": _ratios(params, ident),
        # The last sample, simulated and recorded, in the recording's signs (as read).
        "final": {
            "time": float(recording.time[-1]),
            "simulated": {"theta1": float(best.arm_sign * th1[-1]), "theta2": float(th2[-1])},
            "recorded": {
                "theta1": float(recording.theta1[-1]),
                "theta2": float(recording.theta2[-1]),
            },
        },
        "simulations": runs,
        "options": {
            **options.as_dict(),
            "fmu": path.name if fmu is None else str(fmu),
            "recording": mapping.as_dict(),
        },
    }
    result["fit_seconds"] = elapsed
    if ident["undetermined"]:
        warnings.warn(identifiability_warning(ident), IdentifiabilityWarning, stacklevel=2)
    if figure is not None:
        write_figure(recording, (th1, th2), figure, best.arm_sign)
    if out is not None:
        write_fit({k: v for k, v in result.items() if k != "fit_seconds"}, out)
    return result


__all__ = ["IdentifiabilityWarning", "check_samples", "identify", "plant_fmu_of"]
