"""Experiment configuration of a closed-loop run: scenario, presets, validation.

A :class:`Scenario` holds everything one run needs.  It is built from a preset
plus overrides with flat names (the ``run`` flags with underscores:
``theta2_0``, ``lambda_u``, ``param_error``, ``t_end``, ...), and plant
parameters by their FMU names.

Presets
-------
paper
    The paper's Applied Example: theta2(0) = 0.4 rad, published gains, +15 %
    model error, 10 s.  With these gains the linearised sliding dynamics are
    only marginally stable and every variant diverges.
demo
    The same with theta2(0) = 0.2 rad and lambda_u = 3, where the sliding
    dynamics are stable and the comparison of the paper can be made.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from controllers import ControllerError, ControllerGains, Variant, gain_names
from furuta_model import PendulumParameters, PendulumState, check_state

from . import registry

#: Communication step of the master [s]: the controller runs at 100 Hz (paper).
DEFAULT_STEP = 0.01

#: Most communication steps one run may have: a run is logged in memory (one
#: row per step) and takes ~40 us per step.
MAX_STEPS = 10_000_000

# t_end must be a whole number of steps; t_end / step computed in floating
# point differs from an integer by a few ulp, a real mismatch by far more.
_GRID_TOLERANCE = 1e-9


class ScenarioError(ValueError):
    """A scenario setting is invalid; the message names it."""


@dataclass(frozen=True)
class Scenario:
    """One closed-loop experiment; the defaults are the paper's Applied Example.

    Attributes
    ----------
    controller : Variant or str
        A :class:`controllers.Variant` for the SMC variants, else the name of
        :mod:`cosim.registry` (``lqr``, ``PATH.py:Class``, ``module:Class``).
    controller_params : tuple of (name, value) pairs
        Parameters of a controller other than the SMC variants (whose
        parameters are ``gains``); those not given take their defaults.
    initial_state : PendulumState
        theta1(0) [rad], theta2(0) [rad], omega1(0) [rad/s], omega2(0) [rad/s].
    theta1_ref : float
        Constant base set-point [rad].
    param_error : float
        Relative error of the controller's model parameters m2 l1 l2 I1 I2 [1].
    gains : ControllerGains
    plant : PendulumParameters
        The true plant (the FMU's parameters).
    model_errors : tuple of (name, value) pairs
        Per-parameter relative errors of the controller's model that replace
        ``param_error`` for those parameters (Monte Carlo sweeps).
    t_end : float
        Final time [s]; a whole number of steps.
    step : float
        Communication step and controller sampling period [s].
    """

    controller: Variant | str = Variant.SMC_ANN
    controller_params: tuple = ()
    initial_state: PendulumState = PendulumState(0.0, 0.4, 0.0, 0.0)
    theta1_ref: float = 0.0
    param_error: float = 0.15
    gains: ControllerGains = field(default_factory=ControllerGains)
    plant: PendulumParameters = field(default_factory=PendulumParameters)
    model_errors: tuple = ()
    t_end: float = 10.0
    step: float = DEFAULT_STEP

    def __post_init__(self) -> None:
        try:
            name = registry.canonical_name(self.controller)
            registry.controller_class(name)
            if registry.is_smc(name):
                if self.controller_params:
                    raise ScenarioError(f"the parameters of {name} are its gains: set "
                                        f"{self.controller_params[0][0]} as a gain")
                name = Variant(name)
            else:
                params = tuple((str(k), v) for k, v in self.controller_params)
                object.__setattr__(self, "controller_params", params)
                registry.check_parameters(name, dict(params))
        except registry.ControllerSpecError as exc:
            raise ScenarioError(str(exc)) from None
        object.__setattr__(self, "controller", name)
        for name in ("t_end", "step"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ScenarioError(f"{name} must be finite and > 0, got {value!r}")
        ratio = self.t_end / self.step
        if abs(ratio - round(ratio)) > _GRID_TOLERANCE * max(1.0, ratio):
            raise ScenarioError(
                f"t_end = {self.t_end!r} s is not a whole number of steps of {self.step!r} s")
        if ratio > MAX_STEPS:
            raise ScenarioError(f"t_end / step = {ratio:.4g} steps; at most {MAX_STEPS} "
                                f"(about {MAX_STEPS * 40e-6 / 60:.0f} min of computation)")
        if not math.isfinite(self.theta1_ref):
            raise ScenarioError(f"theta1_ref must be finite, got {self.theta1_ref!r}")
        if not math.isfinite(self.param_error) or self.param_error <= -1.0:
            raise ScenarioError(f"param_error must be finite and > -1, got {self.param_error!r}")
        check_state(self.initial_state)
        try:
            self.controller_model()
        except ValueError as exc:
            raise ScenarioError(str(exc)) from exc

    @property
    def controller_name(self) -> str:
        """The controller's name: ``smc-ann``, ``lqr``, ``/abs/path.py:Class``, ..."""
        return getattr(self.controller, "value", self.controller)

    def controller_parameters(self):
        """The controller's ``Parameters`` instance (the gains for the SMC variants)."""
        if isinstance(self.controller, Variant):
            return self.gains
        return registry.check_parameters(self.controller, dict(self.controller_params))

    @property
    def n_steps(self) -> int:
        """Number N of communication steps; rows k = 0..N are logged."""
        return round(self.t_end / self.step)

    def controller_model(self) -> PendulumParameters:
        """The controller's model: the plant scaled by 1 + error, no damping."""
        return self.plant.model_estimate(self.param_error, **dict(self.model_errors))


_STATE_KEYS = tuple(f"{n}_0" for n in PendulumState._fields)
#: Flat override names accepted by :func:`make_scenario` (besides ``plant``).
SCENARIO_KEYS = ("controller", *_STATE_KEYS, "theta1_ref", "param_error", *gain_names(),
                 "t_end", "step")

#: Overrides of the Scenario defaults (which are the paper's run) per preset.
PRESETS: dict[str, dict] = {
    "paper": {},
    "demo": {"theta2_0": 0.2, "lambda_u": 3.0},
}


def make_scenario(preset: str = "demo", plant: dict | None = None,
                  controller_params: dict | None = None, **overrides) -> Scenario:
    """Scenario of ``preset`` with flat ``overrides`` and plant parameter values.

    Parameters
    ----------
    preset : str
        ``demo`` or ``paper`` (:data:`PRESETS`).
    plant : dict, optional
        True plant parameters by their FMU names (``m2``, ``c1``, ...).
    controller_params : dict, optional
        Parameters of the controller by name (numbers or their text); for the
        SMC variants these are gains, as the flat gain overrides.
    **overrides
        :data:`SCENARIO_KEYS`: ``controller`` (a name of :mod:`cosim.registry`),
        ``theta2_0``, ``lambda_u``, ``t_end``, ...

    Raises
    ------
    ScenarioError
        On an unknown preset or name, or an invalid value (the message names it).
    """
    if preset not in PRESETS:
        raise ScenarioError(f"unknown preset {preset!r}; known: {', '.join(PRESETS)}")
    unknown = sorted(set(overrides) - set(SCENARIO_KEYS))
    if unknown:
        raise ScenarioError(f"unknown scenario setting {unknown[0]!r}")
    values = {**PRESETS[preset], **{k: v for k, v in overrides.items() if v is not None}}
    try:
        controller = registry.canonical_name(values.get("controller", Scenario.controller))
        params = dict(controller_params or {})
        if registry.is_smc(controller):
            for name, value in params.items():
                if name not in gain_names():
                    raise ScenarioError(f"unknown parameter {name!r} of {controller}; "
                                        f"known: {', '.join(gain_names())}")
                if overrides.get(name) is not None:
                    raise ScenarioError(f"gain {name} is set twice")
                values[name] = _gain_value(name, value)
            params = {}
        gains = ControllerGains(**{k: values[k] for k in gain_names() if k in values})
        plant_params = PendulumParameters().with_values(**(plant or {}))
        x0 = PendulumState(*(float(values.get(k, d))
                             for k, d in zip(_STATE_KEYS, Scenario.initial_state)))
        kwargs = {k: float(values[k]) for k in ("theta1_ref", "param_error", "t_end", "step")
                  if k in values}
        return Scenario(controller=controller, controller_params=tuple(params.items()),
                        initial_state=x0, gains=gains, plant=plant_params, **kwargs)
    except (ControllerError, ValueError) as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError(str(exc)) from exc


def _gain_value(name: str, value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"gain {name}: {value!r} is not a number") from None


def with_controller(scenario: Scenario, controller: Variant | str,
                    controller_params: tuple = ()) -> Scenario:
    """The same scenario with another controller (and that controller's parameters)."""
    return replace(scenario, controller=controller, controller_params=tuple(controller_params))
