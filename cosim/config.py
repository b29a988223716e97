"""Experiment configuration of a closed-loop run: scenario, presets, validation.

A :class:`Scenario` holds everything one run needs, with one parameter set
for its controller.  It is built from a preset plus overrides with flat names
(the ``run`` flags with underscores: ``theta2_0``, ``lambda_u``,
``param_error``, ``t_end``, ...), plant parameters by their FMU names, and
the controller's parameters by name.

Presets (their numbers are :mod:`furuta_model.paper`'s)
-------------------------------------------------------
paper
    The paper's Applied Example: theta2(0) = 0.4 rad, published gains, +15 %
    model error, 10 s.  With these gains the linearised sliding dynamics are
    only marginally stable and every variant diverges.
demo
    The same with theta2(0) = 0.2 rad and lambda_u = 3, where the sliding
    dynamics are stable and the comparison of the paper can be made.
swingup
    Beyond the paper: a rig's swing-up from hanging (:data:`SWINGUP_PRESET`
    holds its facts and their justification): the ``swingup`` controller,
    theta2(0) = pi at rest, tau_max = 0.3 N.m, Coulomb friction, 2048-count
    encoders, +15 % model error, 15 s.

A preset's value of a controller parameter (``lambda_u``) applies to the
controllers that have that parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

from furuta_model import PendulumParameters, PendulumState, check_state, paper, whole_steps

from controllers import SWINGUP, ControllerError, gain_names

from . import registry
from .sensor import SensorError, SensorParameters
from .variables import INITIAL_STATE_NAMES

#: Most communication steps one run may have: a run is logged in memory (one
#: row per step) and takes ~40 us per step.
MAX_STEPS = 10_000_000


class ScenarioError(ValueError):
    """A scenario setting is invalid; the message names it."""


@dataclass(frozen=True)
class Scenario:
    """One closed-loop experiment; the defaults are the paper's Applied Example.

    Attributes
    ----------
    controller : str
        A name of :mod:`cosim.registry`: ``smc-sgn``, ``smc-sat``, ``smc-ann``,
        ``lqr``, ``PATH.py:Class`` or ``module:Class``.
    params : object or None
        The controller's parameter set, an instance of its ``Parameters``
        dataclass (for the SMC variants :class:`controllers.ControllerGains`);
        None: its defaults.
    initial_state : PendulumState
        theta1(0) [rad], theta2(0) [rad], omega1(0) [rad/s], omega2(0) [rad/s].
    theta1_ref : float
        Constant base set-point [rad].
    param_error : float
        Relative error of the controller's model parameters m2 l1 l2 I1 I2 [1].
    plant : PendulumParameters
        The true plant (the FMU's parameters).
    model_errors : tuple of (name, value) pairs
        Per-parameter relative errors of the controller's model that replace
        ``param_error`` for those parameters (Monte Carlo sweeps).
    t_end : float
        Final time [s]; a whole number of steps.
    step : float
        Communication step and controller sampling period [s] (the paper's: 100 Hz).
    sensor : SensorParameters
        What the controller measures (:mod:`cosim.sensor`); the default is
        the exact state, the paper's case.
    """

    controller: str = "smc-ann"
    params: object = None
    initial_state: PendulumState = paper.INITIAL_STATE
    theta1_ref: float = paper.THETA1_REF
    param_error: float = paper.MODEL_ERROR
    plant: PendulumParameters = field(default_factory=PendulumParameters)
    model_errors: tuple = ()
    t_end: float = paper.STOP_TIME
    step: float = paper.STEP
    sensor: SensorParameters = SensorParameters()

    def __post_init__(self) -> None:
        try:
            name = registry.canonical_name(self.controller)
            cls = registry.controller_class(name)
            params = self.params
            if params is None:
                params = registry.check_parameters(name, {})
            elif not isinstance(params, getattr(cls, "Parameters", ())):
                raise ScenarioError(
                    f"the parameters of controller {registry.label(name)} are "
                    f"a {_parameters_class_name(cls)}, got {type(params).__name__}"
                )
        except registry.ControllerSpecError as exc:
            raise ScenarioError(str(exc)) from None
        object.__setattr__(self, "controller", name)
        object.__setattr__(self, "params", params)
        for name in ("t_end", "step"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ScenarioError(f"{name} must be finite and > 0, got {value!r}")
        if whole_steps(self.t_end, self.step) is None:
            raise ScenarioError(
                f"t_end = {self.t_end!r} s is not a whole number of steps of {self.step!r} s"
            )
        ratio = self.t_end / self.step
        if ratio > MAX_STEPS:
            raise ScenarioError(
                f"t_end / step = {ratio:.4g} steps; at most {MAX_STEPS} "
                f"(about {MAX_STEPS * 40e-6 / 60:.0f} min of computation)"
            )
        if not math.isfinite(self.theta1_ref):
            raise ScenarioError(f"theta1_ref must be finite, got {self.theta1_ref!r}")
        if not math.isfinite(self.param_error) or self.param_error <= -1.0:
            raise ScenarioError(f"param_error must be finite and > -1, got {self.param_error!r}")
        if not isinstance(self.sensor, SensorParameters):
            raise ScenarioError(
                f"sensor must be a cosim.sensor.SensorParameters, got {type(self.sensor).__name__}"
            )
        check_state(self.initial_state)
        try:
            self.controller_model()
        except ValueError as exc:
            raise ScenarioError(str(exc)) from exc

    @property
    def n_steps(self) -> int:
        """Number N of communication steps; rows k = 0..N are logged."""
        return whole_steps(self.t_end, self.step)

    def controller_model(self) -> PendulumParameters:
        """The controller's model: the plant scaled by 1 + error, no damping."""
        return self.plant.model_estimate(self.param_error, **dict(self.model_errors))

    def __reduce__(self):
        # A plug-in's Parameters class lives in a module loaded from a file, which
        # another process (a sweep's Dask worker) has not imported: the scenario
        # travels with its parameters as plain values, and the parameter set is
        # made again where it arrives (the registry loads the file there).
        values = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "params"}
        params = (
            None
            if self.params is None
            else {f.name: getattr(self.params, f.name) for f in fields(self.params)}
        )
        return _scenario_from_values, (values, params)


def _scenario_from_values(values: dict, params: dict | None) -> Scenario:
    """The Scenario of :meth:`Scenario.__reduce__`'s plain values."""
    if params is not None:
        params = controller_parameters(values["controller"], params)
    return Scenario(**values, params=params)


def _parameters_class_name(cls) -> str:
    params = getattr(cls, "Parameters", None)
    return "no parameters (None)" if params is None else params.__name__


#: Flat override names accepted by :func:`make_scenario` (besides ``plant`` and
#: ``controller_params``); the gains are the SMC variants' parameters.
SCENARIO_KEYS = (
    "controller",
    *INITIAL_STATE_NAMES,
    "theta1_ref",
    "param_error",
    *gain_names(),
    "t_end",
    "step",
)

#: The sensor's settings as :func:`make_scenario` takes them: the fields of
#: :class:`cosim.sensor.SensorParameters`.
SENSOR_KEYS = tuple(f.name for f in fields(SensorParameters))

#: The preset ``swingup``: a rig's swing-up from hanging.  Plant: the paper's with
#:
#: * ``tau_max = 0.3 N.m``: a 20-30 W brushed DC motor (continuous torque ~40 mN.m)
#:   through a 10:1 planetary gearhead of ~80 % efficiency gives ~0.3 N.m continuous
#:   at the arm; its amplifier's current limit is set there.  With the torque at its
#:   limit all the time, the pendulum would reach upright from hanging without a
#:   reversal of its swing only from ~1.5 N.m up, and after one reversal from ~1 N.m;
#:   at 0.3 N.m it takes 6 reversals (3 swings) and ~4 s: a swing-up, not a push.  The
#:   limit also bounds the catch: the unstable mode z = theta2 + omega2 / lambda
#:   (lambda ~ 8 1/s) can be held only while |z| < |(M^-1)_21| tau_max / lambda^2 ~
#:   0.39 rad.
#: * ``fc1 = 0.005 N.m``: the Coulomb friction of the gearhead and motor seen at the
#:   arm (a motor's ~0.5 mN.m no-load friction times the ratio over the efficiency,
#:   10 x 0.5 / 0.8 ~ 6 mN.m) and the arm's bearing.  ``fc2 = 0.0002 N.m``: the
#:   pendulum's two deep-groove ball bearings with contact seals under its 4.8 N
#:   weight (~1e-4 N.m each).  Both with the default smoothing omega_c = 0.01 rad/s.
#: * A model error of +15 % on m2 l1 l2 I1 I2 (the paper's), damping and friction
#:   unmodelled.
#: * Sensor (:mod:`cosim.sensor`): 2048-count encoders on both joints (q = 3.07 mrad),
#:   no noise beyond the counts, rates filtered with a time constant of 7 ms: the count
#:   step over h = 10 ms is a rate resolution of 0.31 rad/s; the filter (a = exp(-h /
#:   7 ms) = 0.24) smooths it by a factor sqrt((1 - a) / (1 + a)) = 0.78 at a lag of
#:   ~8 ms; a longer one lags more than the saturated catch tolerates.
#: * theta2(0) = pi, hanging at rest; 15 s.  The study scores a run a success if
#:   |wrap(theta2)| < 0.02 rad over its last 2 s
#:   (:func:`cosim.studies.swingup_study.success`).
#:
#: The controller :class:`controllers.SwingUpController` catches with the LQR of
#: :data:`controllers.CATCH_WEIGHTS` (its module docstring says why).
SWINGUP_PRESET = {
    "controller": SWINGUP,
    "theta2_0": math.pi,
    "param_error": paper.MODEL_ERROR,
    "t_end": 15.0,
    "encoder_counts": 2048,
    "rate_filter": 0.007,
    "plant": PendulumParameters(tau_max=0.3, fc1=0.005, fc2=0.0002),
}

#: Overrides of the Scenario defaults (which are the paper's run) per preset; a
#: preset's ``plant`` entry is its true plant (default: the paper's).
PRESETS: dict[str, dict] = {
    "paper": {},
    "demo": {**dict(zip(INITIAL_STATE_NAMES, paper.DEMO_INITIAL_STATE)), **paper.DEMO_GAINS},
    "swingup": SWINGUP_PRESET,
}


def controller_parameters(controller: str, values: dict, base=None):
    """The parameter set of ``controller`` with ``values`` (numbers or text) over ``base``.

    ``base``: a parameter set of the same class whose values are the starting
    point (default: the controller's defaults).

    Raises
    ------
    ScenarioError
        On a name the controller does not have, or a value it refuses.
    """
    try:
        name = registry.canonical_name(controller)
        if base is not None:
            values = {**{f.name: getattr(base, f.name) for f in fields(base)}, **values}
        return registry.check_parameters(name, values)
    except registry.ControllerSpecError as exc:
        raise ScenarioError(str(exc)) from None


def _sensor(values: dict) -> SensorParameters:
    """The sensor of ``values``' sensor settings (:data:`SENSOR_KEYS`)."""
    settings = {}
    for key in SENSOR_KEYS:
        if key not in values:
            continue
        try:
            number = float(values[key])
        except (TypeError, ValueError):
            raise ScenarioError(f"{key}: {values[key]!r} is not a number") from None
        value = number
        if key in ("encoder_counts", "noise_seed"):
            if not number.is_integer():
                raise ScenarioError(f"{key} must be a whole number, got {values[key]!r}")
            value = int(number)
        settings[key] = value
    try:
        return SensorParameters(**settings)
    except SensorError as exc:
        raise ScenarioError(str(exc)) from None


def make_scenario(
    preset: str = "demo",
    plant: dict | None = None,
    controller_params: dict | None = None,
    **overrides,
) -> Scenario:
    """Scenario of ``preset`` with flat ``overrides`` and plant parameter values.

    Parameters
    ----------
    preset : str
        ``demo``, ``paper`` or ``swingup`` (:data:`PRESETS`).
    plant : dict, optional
        True plant parameters by their FMU names (``m2``, ``c1``, ...).
    controller_params : dict, optional
        Parameters of the controller by name (numbers or their text); for the
        SMC variants these are gains, as the flat gain overrides.
    **overrides
        :data:`SCENARIO_KEYS`: ``controller`` (a name of :mod:`cosim.registry`),
        ``theta2_0``, ``lambda_u``, ``t_end``, ...; and the sensor's
        :data:`SENSOR_KEYS`: ``encoder_counts`` (counts per revolution, 0:
        exact angles), ``noise_std`` [rad], ``rate_filter`` [s],
        ``noise_seed``.

    Raises
    ------
    ScenarioError
        On an unknown preset or name, or an invalid value (the message names it).
    """
    if preset not in PRESETS:
        raise ScenarioError(f"unknown preset {preset!r}; known: {', '.join(PRESETS)}")
    unknown = sorted(set(overrides) - set(SCENARIO_KEYS) - set(SENSOR_KEYS))
    if unknown:
        raise ScenarioError(f"unknown scenario setting {unknown[0]!r}")
    given = {k: v for k, v in overrides.items() if v is not None}
    values = {**PRESETS[preset], **given}
    preset_plant = values.pop("plant", PendulumParameters())
    try:
        controller = registry.canonical_name(values.get("controller", Scenario.controller))
        known = {info.name for info in registry.parameters(controller)}
        params = dict(controller_params or {})
        flat = {k: v for k, v in given.items() if k in gain_names()}
        for name in flat:
            if name not in known:
                raise ScenarioError(
                    f"controller {registry.label(controller)} has no parameter "
                    f"{name}; its parameters: {', '.join(sorted(known)) or 'none'}"
                )
            if name in params:
                raise ScenarioError(f"parameter {name} is set twice")
        preset_params = {k: v for k, v in PRESETS[preset].items() if k in known}
        params = controller_parameters(controller, {**preset_params, **flat, **params})
        plant_params = preset_plant.with_values(**(plant or {}))
        x0 = PendulumState(
            *(float(values.get(k, d)) for k, d in zip(INITIAL_STATE_NAMES, Scenario.initial_state))
        )
        kwargs = {
            k: float(values[k])
            for k in ("theta1_ref", "param_error", "t_end", "step")
            if k in values
        }
        return Scenario(
            controller=controller,
            params=params,
            initial_state=x0,
            plant=plant_params,
            sensor=_sensor(values),
            **kwargs,
        )
    except registry.ControllerSpecError as exc:
        raise ScenarioError(str(exc)) from None
    except (ControllerError, ValueError) as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError(str(exc)) from exc


def with_controller(scenario: Scenario, controller: str, params: dict | None = None) -> Scenario:
    """The same scenario with another controller and ``params`` (names to values) for it.

    The parameters start from the controller's defaults, or from the
    scenario's own parameter set when the controller takes the same class
    (one SMC variant for another keeps the gains).
    """
    name = registry.canonical_name(controller)
    cls = registry.controller_class(name)
    base = scenario.params if isinstance(scenario.params, getattr(cls, "Parameters", ())) else None
    return replace(
        scenario, controller=name, params=controller_parameters(name, dict(params or {}), base)
    )
