"""The swing-up experiment: a real rig's preset, its controller and its closed loop in process.

Beyond the paper: the pendulum starts hanging at rest and must be swung up
with a motor of limited torque through friction and encoders
(:class:`controllers.SwingUpController`, caught by the LQR of
:mod:`cosim.lqr`).  This module holds the experiment's facts once
(:data:`SWINGUP_PRESET`), builds the controller as the registry will
(:func:`build_controller`), and runs the closed loop in process the way the
master does (:func:`run_swingup`) while the master learns the full circle
(:mod:`controllers.protocol`, rule 5): at t_k = k h it reads the plant's
state, passes it through the sensor (:mod:`cosim.sensor`), calls the
controller's ``step`` and holds the torque over [t_k, t_k + h) while
:func:`furuta_model.advance` integrates the plant (2 RK4 substeps of 5 ms).

The preset, and why
-------------------
Plant: the paper's (m2 = 0.494 kg, l2 = 0.2 m, l1 = 0.05 m, I1 = 0.0027 kg m^2,
its viscous damping) with

* ``tau_max = 0.3 N.m``: a 20-30 W brushed DC motor (continuous torque ~40
  mN.m) through a 10:1 planetary gearhead of ~80 % efficiency gives ~0.3 N.m
  continuous at the arm; its amplifier's current limit is set there.  With
  the torque at its limit all the time, the pendulum would reach upright from
  hanging without a reversal of its swing only from ~1.5 N.m up, and after
  one reversal from ~1 N.m; at 0.3 N.m it takes 6 reversals (3 swings) and
  ~4 s (``benchmarks/swingup_study.py --swings`` shows the count by torque).
  The limit also bounds the catch: the unstable mode
  z = theta2 + omega2 / lambda (lambda ~ 8 1/s) can be held only while
  |z| < |(M^-1)_21| tau_max / lambda^2 ~ 0.39 rad.
* ``fc1 = 0.005 N.m``: the Coulomb friction of the gearhead and motor seen at
  the arm (a motor's ~0.5 mN.m no-load friction times the ratio over the
  efficiency, 10 x 0.5 / 0.8 ~ 6 mN.m) and the arm's bearing.
  ``fc2 = 0.0002 N.m``: the pendulum's two deep-groove ball bearings with
  contact seals under its 4.8 N weight (~1e-4 N.m each).  Both with the
  default smoothing omega_c = 0.01 rad/s: fc1 / omega_c = 0.5 N.m.s/rad keeps
  the friction's stiff mode inside RK4's stability region at the 5 ms substep
  (h lambda ~ 0.9, see :mod:`furuta_model.dynamics`).
* A model error of +15 % on m2 l1 l2 I1 I2 (``model_estimate(0.15)``, as the
  paper's), damping and friction unmodelled.
* Sensor: 2048-count encoders on both joints (q = 3.07 mrad), no noise
  beyond the counts, rates filtered with a time constant of 7 ms: the count
  step over h = 10 ms is a rate resolution of 0.31 rad/s; the filter
  (a = exp(-h / 7 ms) = 0.24) smooths it by a factor sqrt((1 - a) / (1 + a))
  = 0.78 at a lag of ~8 ms, a longer one lags more than the saturated catch
  tolerates (10 ms: the worst catch time of the study rises from 5.3 s to
  6.4 s).
* theta2(0) = pi, hanging at rest; 15 s; the run succeeds if
  |wrap(theta2)| < 0.02 rad over its last 2 s.
* The catch LQR: Q = diag(0.003, 1, 0.001, 0.025), R = 40, a gentle design
  (K ~ (-0.008, -2.1, -0.012, -0.29) on the preset's model) whose saturated basin is widest on the
  approach of the swing-up (tuned with the controller's settings, which are
  the defaults of :class:`controllers.SwingUpParameters`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import NamedTuple

from controllers import SwingUpController, SwingUpParameters, wrap_angle
from controllers.swingup import BALANCE
from furuta_model import PendulumParameters, PendulumState, advance

from .lqr import LqrController, LqrWeights, design_gain
from .sensor import Sensor, SensorParameters

#: |wrap(theta2)| [rad] below which the pendulum counts as balanced.
SUCCESS_ANGLE = 0.02
#: The pendulum must stay balanced over the last this many seconds [s].
SUCCESS_HOLD = 2.0

#: The plant of the swing-up: the paper's with a torque limit and friction (module docstring).
SWINGUP_PLANT = PendulumParameters(tau_max=0.3, fc1=0.005, fc2=0.0002)


@dataclass(frozen=True)
class SwingUpPreset:
    """Everything one swing-up run needs; the defaults are the preset (module docstring).

    Attributes
    ----------
    plant : PendulumParameters
        The true plant.
    param_error : float
        Relative error of the controller's m2 l1 l2 I1 I2 [1].
    initial_state : PendulumState
        [rad, rad, rad/s, rad/s].
    sensor : SensorParameters
    controller : SwingUpParameters
    catch_weights : LqrWeights
        The weights of the catch LQR.
    t_end, step : float
        Final time and communication step [s].
    """

    plant: PendulumParameters = SWINGUP_PLANT
    param_error: float = 0.15
    initial_state: PendulumState = PendulumState(0.0, math.pi, 0.0, 0.0)
    sensor: SensorParameters = field(default_factory=lambda: SensorParameters(
        encoder_counts=2048, rate_filter=0.007))
    controller: SwingUpParameters = field(default_factory=SwingUpParameters)
    catch_weights: LqrWeights = field(default_factory=lambda: LqrWeights(
        q_theta1=0.003, q_theta2=1.0, q_omega1=0.001, q_omega2=0.025, r=40.0))
    t_end: float = 15.0
    step: float = 0.01

    def __post_init__(self) -> None:
        for name in ("t_end", "step"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0 [s], got {value!r}")

    @property
    def n_steps(self) -> int:
        """Number N of communication steps; points k = 0..N."""
        return round(self.t_end / self.step)

    def model(self, **errors: float) -> PendulumParameters:
        """The controller's model: ``param_error``, or per-parameter ``errors`` where given."""
        return self.plant.model_estimate(self.param_error, **errors)


#: The swing-up preset.
SWINGUP_PRESET = SwingUpPreset()


def build_controller(model: PendulumParameters, preset: SwingUpPreset = SWINGUP_PRESET,
                     theta1_ref: float = 0.0) -> SwingUpController:
    """The swing-up of ``model``, caught by the LQR designed on ``model`` at the preset's step.

    What the registry will do for a swing-up scenario: the LQR needs scipy,
    which :mod:`controllers` may not import, so the master builds it and
    passes it in.
    """
    catch = LqrController(design_gain(model, preset.step, preset.catch_weights))
    return SwingUpController(model, catch, preset.controller, theta1_ref)


class SwingUpRun(NamedTuple):
    """The rows of one swing-up run, one per communication point k = 0..N.

    Each column is a tuple of floats: ``time`` [s], the plant's true state
    ``theta1 theta2 omega1 omega2`` [rad, rad, rad/s, rad/s] at t_k, the
    torque ``tau`` [N.m] held over [t_k, t_k + h), and the controller's
    ``energy_error`` [J], ``mode`` (0 swing, 1 balance), ``kinetic_scale`` [1].
    """

    time: tuple
    theta1: tuple
    theta2: tuple
    omega1: tuple
    omega2: tuple
    tau: tuple
    energy_error: tuple
    mode: tuple
    kinetic_scale: tuple


def run_swingup(preset: SwingUpPreset = SWINGUP_PRESET, model: PendulumParameters | None = None,
                initial_state=None, knocks: dict | None = None) -> SwingUpRun:
    """One closed-loop run of ``preset`` in process, as the master runs one.

    Parameters
    ----------
    model : PendulumParameters, optional
        The controller's model (default: ``preset.model()``).
    initial_state : sequence of 4 float, optional
        Default ``preset.initial_state``.
    knocks : dict, optional
        ``{k: delta_omega2}``: a tap on the pendulum, ``delta_omega2`` [rad/s]
        added to its rate just after the step that ends at t_k (the state the
        controller then measures at t_k has it).
    """
    model = preset.model() if model is None else model
    controller = build_controller(model, preset)
    sensor = Sensor(preset.sensor, preset.step)
    knocks = knocks or {}
    x = tuple(float(v) for v in (preset.initial_state if initial_state is None
                                 else initial_state))
    h, n = preset.step, preset.n_steps
    rows = []
    for k in range(n + 1):
        if k in knocks:
            x = (x[0], x[1], x[2], x[3] + knocks[k])
        out = controller.step(sensor.measure(x))
        rows.append((k * h, *x, out.tau, out.energy_error, float(out.mode), out.kinetic_scale))
        if k < n:
            x = advance(x, out.tau, preset.plant, h)
    return SwingUpRun(*zip(*rows))


class SwingUpMetrics(NamedTuple):
    """The figures of one swing-up run."""

    success: bool               #: |wrap(theta2)| < SUCCESS_ANGLE over the last SUCCESS_HOLD
    catch_time: float           #: first hand-over to the balancing controller [s] (NaN: none)
    theta1_excursion: float     #: peak |theta1 - theta1(0)| [rad]
    peak_torque: float          #: peak |tau| [N.m]
    catches: int                #: hand-overs to the balancing controller
    reversals: int              #: reversals of the swing (omega2 changes sign) before the catch


def swingup_metrics(run: SwingUpRun, hold: float = SUCCESS_HOLD,
                    angle: float = SUCCESS_ANGLE) -> SwingUpMetrics:
    """The figures of ``run`` (:class:`SwingUpMetrics`)."""
    t_end = run.time[-1]
    # The hold window's start on the grid, with a tolerance far below one step.
    held = [wrap_angle(th) for t, th in zip(run.time, run.theta2) if t >= t_end - hold - 1e-9]
    success = all(abs(th) < angle for th in held)
    modes = run.mode
    first = next((k for k, m in enumerate(modes) if m == BALANCE), None)
    catches = sum(1 for a, b in zip(modes, modes[1:]) if a != BALANCE and b == BALANCE)
    catches += modes[0] == BALANCE
    end = len(modes) if first is None else first
    rates = run.omega2[:end]
    reversals = sum(1 for a, b in zip(rates, rates[1:]) if a * b < 0.0)
    return SwingUpMetrics(
        success, math.nan if first is None else run.time[first],
        max(abs(th - run.theta1[0]) for th in run.theta1), max(abs(u) for u in run.tau),
        catches, reversals)


def model_error_draws(n: int, seed: int, bound: float = 0.15) -> list[dict]:
    """``n`` draws of independent relative errors, uniform in [-bound, bound], of m2 l1 l2 I1 I2.

    numpy's ``default_rng(seed)``: one row of five per draw, in the order of
    :data:`furuta_model.UNCERTAIN_PARAMETERS`.
    """
    import numpy as np

    from furuta_model import UNCERTAIN_PARAMETERS

    rng = np.random.default_rng(seed)
    return [dict(zip(UNCERTAIN_PARAMETERS, (float(v) for v in rng.uniform(-bound, bound, 5))))
            for _ in range(n)]


#: Initial states of the robustness study: hanging at rest, +-0.05 rad off, +-0.1 rad/s.
STUDY_INITIAL_STATES = (PendulumState(0.0, math.pi, 0.0, 0.0),
                        PendulumState(0.0, math.pi + 0.05, 0.0, 0.0),
                        PendulumState(0.0, math.pi - 0.05, 0.0, 0.0),
                        PendulumState(0.0, math.pi, 0.0, 0.1),
                        PendulumState(0.0, math.pi, 0.0, -0.1))


def with_plant(preset: SwingUpPreset, **values: float) -> SwingUpPreset:
    """``preset`` with some plant parameters replaced (a study of the plant's variations)."""
    return replace(preset, plant=preset.plant.with_values(**values))
