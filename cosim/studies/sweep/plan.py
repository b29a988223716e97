"""The runs of a sweep, in run order, and the Monte Carlo draws of their model errors."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np
from furuta_model import UNCERTAIN_PARAMETERS, parameter_names

from controllers import ControllerGains, gain_names
from cosim import registry
from cosim.config import SENSOR_KEYS, Scenario, ScenarioError, make_scenario, with_controller
from cosim.variables import INITIAL_STATE_NAMES

from .axes import (
    _SCENARIO_SETTINGS,
    ERROR_BOUND,
    MODEL_ERROR_PREFIX,
    PLANT_PREFIX,
    SweepSpecError,
)
from .spec import SweepSpec


@dataclass(frozen=True)
class PlannedRun:
    """One run of a sweep: its index, its scenario and its scenario columns' values."""

    index: int
    scenario: Scenario
    settings: tuple


def monte_carlo_draws(spec: SweepSpec) -> np.ndarray:
    """Relative model errors of every sample, shape (points, samples, 5) [1].

    Column order :data:`furuta_model.UNCERTAIN_PARAMETERS`.  Drawn at once
    from ``default_rng(seed)`` in run order: uniform in [-1, 1) scaled by the
    point's bound E, i.e. uniform in [-E, E).  With ``spec.common_draws`` the
    first point's unit draws serve every point.  Empty without Monte Carlo.
    """
    if not spec.monte_carlo:
        return np.zeros((spec.n_points, 0, len(UNCERTAIN_PARAMETERS)))
    rng = np.random.default_rng(spec.seed)
    points = 1 if spec.common_draws else spec.n_points
    unit = rng.uniform(-1.0, 1.0, size=(points, spec.monte_carlo, len(UNCERTAIN_PARAMETERS)))
    return unit * _bounds(spec)[:, None, None]


def _points(spec: SweepSpec):
    names = [a.name for a in spec.axes]
    for values in itertools.product(*(a.values for a in spec.axes)):
        yield dict(zip(names, values))


def _bounds(spec: SweepSpec) -> np.ndarray:
    return np.array([p.get(ERROR_BOUND, spec.param_error_max) for p in _points(spec)])


def scenario_values(scenario: Scenario, gains: ControllerGains) -> dict:
    """The resolved scenario as flat columns (controller, settings, plant, model errors).

    The gain columns are ``gains``, the sweep's setting of the SMC variants'
    gains at this grid point (a controller without them does not use them);
    a controller other than the SMC variants adds its parameters, resolved.
    """
    values = {"controller": scenario.controller}
    errors = dict(scenario.model_errors)
    initial = dict(zip(INITIAL_STATE_NAMES, scenario.initial_state))
    for key in _SCENARIO_SETTINGS:
        if key in INITIAL_STATE_NAMES:
            values[key] = initial[key]
        elif key in gain_names():
            values[key] = getattr(gains, key)
        else:
            values[key] = getattr(scenario, key)
    for key in SENSOR_KEYS:
        values[key] = getattr(scenario.sensor, key)
    for name in parameter_names():
        values[PLANT_PREFIX + name] = getattr(scenario.plant, name)
    for name in UNCERTAIN_PARAMETERS:
        values[MODEL_ERROR_PREFIX + name] = float(errors.get(name, scenario.param_error))
    if not registry.is_smc(scenario.controller):
        for info in registry.parameters(scenario.controller):
            values[info.name] = getattr(scenario.params, info.name)
    return values


def _describe(point: dict) -> str:
    return ", ".join(f"{k}={v:g}" for k, v in point.items() if k != ERROR_BOUND) or "base"


def plan_runs(spec: SweepSpec) -> list[PlannedRun]:
    """Every run of ``spec`` in run order, with validated scenarios.

    Raises
    ------
    SweepSpecError
        If a grid point gives an invalid scenario (the message names the point).
    """
    draws = monte_carlo_draws(spec)
    columns = spec.scenario_columns()
    param_names = set(spec.controller_param_names())
    runs = []
    for p, point in enumerate(_points(spec)):
        overrides, plant, model_errors, params = {}, {}, {}, {}
        for name, value in point.items():
            if name in param_names and name not in _SCENARIO_SETTINGS:
                params[name] = value
            elif name.startswith(PLANT_PREFIX):
                plant[name[len(PLANT_PREFIX) :]] = value
            elif name.startswith(MODEL_ERROR_PREFIX):
                model_errors[name[len(MODEL_ERROR_PREFIX) :]] = value
            elif name != ERROR_BOUND:
                overrides[name] = value
        if spec.t_end is not None:
            overrides["t_end"] = spec.t_end
        try:
            # The point's settings on the default controller, an SMC variant: its
            # parameters are the point's gain settings.
            # (A preset's own controller, the swing-up's, is replaced by the default.)
            base = make_scenario(
                spec.preset, plant=plant, controller=Scenario.controller, **overrides
            )
            if model_errors:
                base = replace(base, model_errors=tuple(model_errors.items()))
        except ScenarioError as exc:
            raise SweepSpecError(f"grid point {_describe(point)}: {exc}") from None
        bound = point.get(ERROR_BOUND, spec.param_error_max)
        for k in range(spec.n_samples):
            sampled = base
            extra = {}
            if spec.monte_carlo:
                errors = tuple(zip(UNCERTAIN_PARAMETERS, map(float, draws[p, k])))
                sampled = replace(base, model_errors=errors)
                extra = {"sample": k, ERROR_BOUND: float(bound)}
            for controller in spec.controllers:
                try:
                    scenario = with_controller(sampled, controller, params)
                except ScenarioError as exc:
                    raise SweepSpecError(f"grid point {_describe(point)}: {exc}") from None
                values = {**scenario_values(scenario, base.params), **extra}
                runs.append(PlannedRun(len(runs), scenario, tuple(values.get(c) for c in columns)))
    return runs
