"""The fit's files: ``FIT.json`` (written and read back), its figure and its one-screen summary.

``FIT.json`` holds every plant parameter (fitted or fixed) under
``parameters``, in the model's conventions, so that ``run --plant-file``,
a sweep and an SSP parameter set can take them as they are.  ``tau_max`` is
``null`` where the plant has no torque limit (JSON has no infinity).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from furuta_model import PendulumParameters, parameter_names

from cosim.results import atomic_open, atomic_path

#: The ``format`` entry of a FIT.json, checked when one is read.
FORMAT = "furuta-cosim fit 1"


class FitFileError(ValueError):
    """A FIT.json cannot be read (the message names the file and the problem)."""


def _json_value(value):
    return None if isinstance(value, float) and math.isinf(value) else value


def write_fit(fit: dict, path: str | Path) -> Path:
    """Write ``fit`` (see :func:`cosim.identification.identify`) as JSON, atomically."""
    data = {**fit, "parameters": {k: _json_value(v) for k, v in fit["parameters"].items()}}
    with atomic_open(path) as f:
        json.dump(data, f, indent=2, allow_nan=False)
        f.write("\n")
    return Path(path)


def read_fit(path: str | Path) -> dict:
    """The plant parameters of a FIT.json by name (``tau_max`` null -> inf).

    Raises
    ------
    FitFileError
        If the file is missing, not JSON, not a fit, or a parameter is unknown
        or invalid.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise FitFileError(f"fit file not found: {path}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FitFileError(f"{path}: not a JSON file ({exc})") from None
    if (
        not isinstance(data, dict)
        or data.get("format") != FORMAT
        or not isinstance(data.get("parameters"), dict)
    ):
        raise FitFileError(
            f"{path}: not a fit of 'python -m cosim identify' "
            f"(no format {FORMAT!r} with parameters)"
        )
    values = {}
    for name, value in data["parameters"].items():
        if name not in parameter_names():
            raise FitFileError(f"{path}: unknown plant parameter {name!r}")
        if value is None and name == "tau_max":
            value = math.inf
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise FitFileError(f"{path}: parameter {name} is not a number: {value!r}")
        values[name] = float(value)
    try:
        PendulumParameters().with_values(**values)
    except ValueError as exc:
        raise FitFileError(f"{path}: {exc}") from None
    return values


def plant_axes(values: dict, grid=()) -> list[str]:
    """One-value sweep axes ``plant.NAME=VALUE`` of a fit's parameters, except those that
    ``grid`` (axes as ``--grid`` takes them) sweeps itself; a sweep of the fitted plant."""
    swept = {
        axis.partition("=")[0].strip()
        if isinstance(axis, str)
        else getattr(axis, "name", None) or axis[0]
        for axis in grid
    }
    return [
        f"plant.{name}={value!r}"
        for name, value in values.items()
        if f"plant.{name}" not in swept and math.isfinite(value)
    ]


def around(path: str | Path, names, k: float = 2.0, count: int = 5) -> list[str]:
    """Sweep axes ``plant.NAME=LO:HI:COUNT`` of fitted parameters, value +- k standard errors
    (clipped at 0, below which no parameter is valid), from a FIT.json.

    Raises
    ------
    FitFileError
        If a name is not a fitted parameter with a standard error in the file.
    """
    values = read_fit(path)
    errors = json.loads(Path(path).read_text()).get("standard_errors", {})
    axes = []
    for name in names:
        se = errors.get(name)
        if not isinstance(se, (int, float)) or isinstance(se, bool):
            raise FitFileError(
                f"{path}: {name} has no standard error (it is not fitted, or "
                f"the recording does not determine it)"
            )
        v = values[name]
        axes.append(f"plant.{name}={max(v - k * se, 0.0)!r}:{v + k * se!r}:{count}")
    return axes


def summary(fit: dict) -> str:
    """A one-screen text of the fit."""
    ident = fit["identifiability"]
    se = fit["standard_errors"]
    lines = [
        f"fit of {fit['data']} ({fit['samples']} samples, "
        f"{fit['time_span'][0]:g} to {fit['time_span'][1]:g} s) through "
        f"{fit['options']['fmu']}"
    ]
    signs = fit["arm_sign"]
    per_sign = ", ".join(
        f"{s}: theta1 {r['theta1']:.4f} theta2 {r['theta2']:.4f} rad"
        for s, r in signs["rms"].items()
    )
    lines.append(f"arm sign {signs['chosen']:+d} (RMS by sign: {per_sign})")
    lines.append(
        f"RMS theta1 {fit['rms']['theta1']:.4f} rad, theta2 {fit['rms']['theta2']:.4f} rad"
    )
    lines.append(f"{'parameter':<10} {'value':>13} {'std. error':>12}")
    for name in fit["options"]["fit"]:
        e = se[name]
        lines.append(
            f"{name:<10} {fit['parameters'][name]:>13.6g} "
            f"{'undetermined' if e is None else f'{e:.3g}':>12}"
        )
    fixed = ", ".join(f"{k}={v:g}" for k, v in fit["options"]["fix"].items())
    lines.append(f"fixed: {fixed or 'none (the others at their defaults)'}")
    x0 = ", ".join(f"{k}={v:.4f}" for k, v in fit["initial_state"].items())
    lines.append(f"initial state: {x0}")
    end = fit["final"]
    lines.append(
        f"at t = {end['time']:g} s, in the recording's signs: simulated theta1 "
        f"{end['simulated']['theta1']:.4f} theta2 {end['simulated']['theta2']:.4f}; "
        f"recorded theta1 "
        f"{end['recorded']['theta1']:.4f} theta2 {end['recorded']['theta2']:.4f} rad"
    )
    lines.append(f"collinearity index {ident['collinearity_index']:.3g}")
    if ident["strongly_correlated"]:
        lines.append(
            f"correlated beyond 0.99 (determined mostly together): "
            f"{', '.join(ident['strongly_correlated'])}"
        )
    if not fit.get("converged", True):
        lines.append(
            "warning: the fit stopped at the solver's evaluation limit, not at a "
            "tolerance: try --starts or other --start values"
        )
    if ident.get("held"):
        lines.append(
            f"{ident['held']} was held at its start value while fitting (the data "
            f"cannot set it); the others of its set follow as ratios to it"
        )
    if ident["undetermined"]:
        lines.append("warning: " + identifiability_warning(ident))
    return "\n".join(lines)


def identifiability_warning(ident: dict) -> str:
    """One line naming what the data does not determine, and what to fix."""
    names = ", ".join(ident["undetermined"])
    if ident["only_ratios"]:
        return (
            f"the recording determines only the ratios of {names} (no torque fixes their "
            f"scale): fix one, for example --fix m2=VALUE"
        )
    return f"the recording does not determine {names}: fix one of them with --fix NAME=VALUE"


def write_figure(recording, simulated, path: str | Path, arm_sign: int) -> Path:
    """Measured against fitted angles and their residuals, as a PNG (matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = recording.time
    th1, th2 = simulated
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    try:
        meas1 = arm_sign * recording.theta1
        for ax, meas, sim, label in (
            (axes[0], meas1, th1, "theta1"),
            (axes[1], recording.theta2, th2, "theta2"),
        ):
            ax.plot(t, meas, ".", ms=2.5, color="0.35", label="recorded")
            ax.plot(t, sim, "-", lw=1.2, color="C0", label="fitted model")
            ax.set_ylabel(f"{label} [rad]")
            ax.legend(loc="upper right", fontsize=8)
        axes[0].set_title(
            "arm angle (model sign)"
            if arm_sign == 1
            else "arm angle (recording's sign reversed to the model's)",
            fontsize=9,
        )
        axes[2].plot(t, th1 - meas1, lw=0.8, label="theta1")
        axes[2].plot(t, th2 - recording.theta2, lw=0.8, label="theta2")
        axes[2].set_ylabel("residual [rad]")
        axes[2].set_xlabel("time [s]")
        axes[2].legend(loc="upper right", fontsize=8)
        fig.tight_layout()
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
    return Path(path)


__all__ = [
    "FORMAT",
    "FitFileError",
    "around",
    "identifiability_warning",
    "plant_axes",
    "read_fit",
    "summary",
    "write_figure",
    "write_fit",
]
