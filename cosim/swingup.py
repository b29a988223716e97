"""The swing-up experiment: a rig's preset and the controller the registry builds for it.

Beyond the paper: the pendulum starts hanging at rest and is swung up with a
motor of limited torque, through friction and encoders, by the energy
control of :class:`controllers.SwingUpController`, which hands over to a
balancing controller (``catch``: the LQR of :mod:`cosim.lqr` by default, or
``smc-ann`` / ``smc-sat``).  This module holds the experiment's facts once:
the preset (:data:`SWINGUP_PRESET`, ``--preset swingup``), the catch
controllers' designs, and the success criterion (:func:`success`).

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
  ~4 s: a swing-up, not a push.  The limit also bounds the catch: the
  unstable mode z = theta2 + omega2 / lambda (lambda ~ 8 1/s) can be held
  only while |z| < |(M^-1)_21| tau_max / lambda^2 ~ 0.39 rad.
* ``fc1 = 0.005 N.m``: the Coulomb friction of the gearhead and motor seen at
  the arm (a motor's ~0.5 mN.m no-load friction times the ratio over the
  efficiency, 10 x 0.5 / 0.8 ~ 6 mN.m) and the arm's bearing.
  ``fc2 = 0.0002 N.m``: the pendulum's two deep-groove ball bearings with
  contact seals under its 4.8 N weight (~1e-4 N.m each).  Both with the
  default smoothing omega_c = 0.01 rad/s.
* A model error of +15 % on m2 l1 l2 I1 I2 (the paper's), damping and
  friction unmodelled.
* Sensor (:mod:`cosim.sensor`): 2048-count encoders on both joints
  (q = 3.07 mrad), no noise beyond the counts, rates filtered with a time
  constant of 7 ms: the count step over h = 10 ms is a rate resolution of
  0.31 rad/s; the filter (a = exp(-h / 7 ms) = 0.24) smooths it by a factor
  sqrt((1 - a) / (1 + a)) = 0.78 at a lag of ~8 ms; a longer one lags more
  than the saturated catch tolerates.
* theta2(0) = pi, hanging at rest; 15 s; the run succeeds if
  |wrap(theta2)| < 0.02 rad over its last 2 s (:func:`success`).
* The catch LQR: Q = diag(0.003, 1, 0.001, 0.025), R = 40
  (:data:`CATCH_WEIGHTS`), a gentle design whose saturated basin is widest
  on the approach of the swing-up (tuned with the controller's settings,
  the defaults of :class:`controllers.SwingUpParameters`).  The catch SMC
  variants take the demo preset's gains (:data:`CATCH_GAINS`).
"""

from __future__ import annotations

import math

from controllers import (ControllerGains, SlidingModeController, SwingUpController,
                         SwingUpParameters, wrap_angle)
from controllers.swingup import BALANCE
from furuta_model import TIME_TOLERANCE, PendulumParameters, paper

from .lqr import LqrController, LqrWeights, design_gain

# numpy is imported where the figures of a run are computed: ``python -m cosim
# run`` loads this module with the presets and does not pay for numpy.

#: |wrap(theta2)| [rad] below which the pendulum counts as balanced.
SUCCESS_ANGLE = 0.02
#: The pendulum must stay balanced over the last this many seconds of a run [s].
SUCCESS_HOLD = 2.0

#: The preset ``swingup`` (:data:`cosim.config.PRESETS`), the module docstring's facts.
SWINGUP_PRESET = {
    "controller": "swingup",
    "theta2_0": math.pi,
    "param_error": paper.MODEL_ERROR,
    "t_end": 15.0,
    "encoder_counts": 2048,
    "rate_filter": 0.007,
    "plant": PendulumParameters(tau_max=0.3, fc1=0.005, fc2=0.0002),
}

#: Weights of the catch LQR (module docstring).
CATCH_WEIGHTS = LqrWeights(q_theta1=0.003, q_theta2=1.0, q_omega1=0.001, q_omega2=0.025, r=40.0)
#: Gains of the catch SMC variants: the demo preset's (stable sliding dynamics).
CATCH_GAINS = ControllerGains(**paper.DEMO_GAINS)


class SwingUp(SwingUpController):
    """``--controller swingup``: the swing-up with the catch controller its ``catch`` names.

    The master's class for the registry: the catch LQR is designed here with
    scipy, which :mod:`controllers` may not import.  The catch sees theta1
    relative to where it caught, so its set-point is 0.
    """

    @classmethod
    def from_scenario(cls, scenario, params: SwingUpParameters | None = None, catch=None):
        """The swing-up of ``scenario``'s model, step and set-point, with its catch built."""
        params = SwingUpParameters() if params is None else params
        if catch is None:
            catch = build_catch(params.catch, scenario.controller_model(), scenario.step)
        return cls(scenario.controller_model(), catch, params, scenario.theta1_ref)


def build_catch(name: str, model, step: float):
    """The balancing controller ``name`` (``lqr``, ``smc-ann``, ``smc-sat``) of ``model``.

    Parameters
    ----------
    model : PendulumParameters
        The controller's model.
    step : float
        Sampling period [s].
    """
    if name == "lqr":
        return LqrController(design_gain(model, step, CATCH_WEIGHTS))
    return SlidingModeController(model, CATCH_GAINS, name, dt=step)


def success(columns, hold: float = SUCCESS_HOLD, angle: float = SUCCESS_ANGLE) -> bool:
    """True if |wrap(theta2)| < ``angle`` [rad] at every row of the last ``hold`` [s].

    ``columns``: a run's ``{name: array}`` (:meth:`cosim.RunResult.columns`)
    or its DataFrame.  A run that diverged before its end fails (its last
    row is not at the scenario's end, which the caller checks with
    ``diverged``).
    """
    import numpy as np

    t = np.asarray(columns["time"], dtype=float)
    theta2 = np.asarray(columns["theta2"], dtype=float)
    # logged times are k h in floating point, a few ulp off the grid
    last = t >= t[-1] - hold - TIME_TOLERANCE
    wrapped = np.array([wrap_angle(v) for v in theta2[last]])
    return bool(np.all(np.abs(wrapped) < angle))


def catch_time(columns) -> float:
    """The first time the swing-up handed over to its catch controller [s] (NaN: never)."""
    import numpy as np

    mode = np.asarray(columns["mode"], dtype=float)
    caught = np.flatnonzero(mode == BALANCE)
    return float(np.asarray(columns["time"])[caught[0]]) if len(caught) else math.nan


__all__ = ["CATCH_GAINS", "CATCH_WEIGHTS", "SUCCESS_ANGLE", "SUCCESS_HOLD", "SWINGUP_PRESET",
           "SwingUp", "build_catch", "catch_time", "success"]
