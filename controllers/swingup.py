"""Swing-up from hanging by energy control, with a hand-over to a balancing controller.

Åström and Furuta, "Swinging up a pendulum by energy control", Automatica 36
(2000): pump the pendulum's energy E towards its value E_up at upright rest
with the largest torque of the right sign; hand over to a balancing controller
(``catch``: the LQR of :mod:`controllers.lqr` by default, or the SMC variants
``smc-ann``, ``smc-sat``) once the pendulum arrives near upright with the
right energy; swing again when it loses the pendulum.  While swinging::

    u = sat( sat(k (E_rho - E_up) sgn(omega2 cos theta2)) - k_p p1
             - k_theta (theta1 - theta1_ref) )

every sat at +-tau_max, E_rho the energy with the learnt kinetic scale rho
(below), p1 the arm's angular momentum.

Sign convention of this model
-----------------------------
The coupling entry of the mass matrix is M12 = +m2 l1 l2 cos(theta2)
(:mod:`furuta_model.dynamics`; the paper's theta1 and tau are this model's
-theta1 and -tau).  theta2 is measured from upright: hanging is theta2 = pi,
E_up = energy((0, 0, 0, 0)) = m2 g l2.  The torque changes E (below) at the
rate dE/dt = -(M12 / M11) omega2 tau, so ``k > 0`` pumps energy in while
E < E_up: with tau = k (E - E_up) sgn(omega2 cos theta2),
dE/dt = -(m2 l1 l2 / M11) k (E - E_up) |omega2 cos theta2| >= 0 and
V = (E - E_up)^2 / 2 decreases (Åström and Furuta's argument).  In the
paper's convention the same law has k < 0.  ``tests/controllers/test_swingup.py`` checks
the rate on the equations and the pumping on the plant.

Which energy
------------
``E = energy(x, model) - p1^2 / (2 M11)`` with p1 = M11 omega1 + M12 omega2,
the angular momentum of the cyclic arm angle theta1 (dp1/dt is the torque on
the base less its friction).  E equals (M22 - M12^2 / M11) omega2^2 / 2 +
m2 g l2 cos(theta2): the pendulum's energy with the inertia it has when the
arm is free to recoil.  Differentiating along the motion,

    dE/dt = -(M12 / M11) omega2 tau + p1^2 M11'(theta2) omega2 / (2 M11^2)
            - c2 omega2^2 + (M12 / M11) omega2 c1 omega1 (+ the Coulomb terms alike),

so E is constant along a free, undamped motion with p1 = 0.  The alternatives:

* the pendulum's own energy ``energy((0, theta2, 0, omega2), model)``, with the
  inertia M22 of a pendulum on a fixed pivot, is the right one for Åström and
  Furuta's cart, whose acceleration is the input.  Here the arm is light
  against the pendulum (M12^2 / (M11 M22) = 0.29 hanging, at the paper's
  values): it recoils under every swing, M22 overstates the kinetic energy at
  the bottom by ~40 %, and the controller stops pumping with the pendulum
  ~1.1 rad short of upright (measured);
* the total energy counts the arm's spin: E = E_up is reached by spinning
  the arm with the pendulum hanging.

The term -k_p p1 keeps p1, the arm's spin, near zero (the base does not run
away, and the p1^2 term above stays small); -k_theta (theta1 - theta1_ref)
pulls the arm back slowly.  The pumping term is saturated first, so that these
two are not swamped by it while the energy is far from E_up.

The model error and the kinetic scale rho
-----------------------------------------
E is computed with the controller's model, whose ratio of kinetic to
potential energy is off when m2 l1 l2 I1 I2 are (15 % errors in each move it
by up to ~30 % at the bottom of the swing): along the true orbit through
upright the model's E is then above E_up at the bottom and below it near the
top (or the reverse), and the law settles on an orbit that does not reach
the top (without learning, the preset's +15 % error leaves the pendulum
short for good: tests/controllers/test_swingup.py).  The apex angle, which the
encoder measures without any model, tells the truth, so the controller
scales the model's kinetic energy by rho (E_rho = rho T + V) and learns rho
once per half swing:

* at an apex (omega2 changes sign) in the upper half, after a half swing in
  which the controller judged the energy sufficient (E_rho > E_up, it braked),
  the apex is short of upright by m2 g l2 (1 - cos theta2): the kinetic energy
  was overstated, rho shrinks by the factor 1 - gamma (shortfall) / (2 m2 g l2);
* when the pendulum passes over the top, its kinetic energy there is the
  excess: rho grows by the factor 1 + gamma (rho T) / (2 m2 g l2).

(2 m2 g l2 is the kinetic energy at the bottom of the orbit through upright.)
While the torque pumps at its limit, the apexes say nothing of rho and it is
left alone.  Unlike an additive bias of the target, rho vanishes from E near
the top, where the kinetic energy is small: the pumping stops as the pendulum
arrives and the arm terms settle p1 for the catch.  rho is kept across a
release (it is the model's, not one swing's) and bounded to [0.5, 2].

Hand-over
---------
Swing -> balance at the sample where the pendulum enters |wrap(theta2)| <
``catch_angle`` (once per approach, so that the energy test is made at that
angle, where it measures the approach's speed: nearer upright E - E_up
vanishes for any speed), if |E - E_up| < ``energy_tolerance`` (near upright
the kinetic energy is small, so the model's E is close to the true one and
rho does not enter) and |omega1| < ``catch_rate`` (a spinning arm makes
upright more unstable through the centrifugal term m2 l2^2 sin cos omega1^2,
and the balancing controller would spend its torque on the arm).
Balance -> swing when |wrap(theta2)| > ``release_angle``.  The balancing
controller sees (theta1 - theta1_catch, wrap(theta2), omega1, omega2):

* theta2 wrapped to (-pi, pi]: after a swing-up it is 2 pi n away from the
  0 that its linear design assumes;
* theta1 relative to where it caught: the swing-up leaves the arm a few
  radians away from theta1_ref, and any theta1 is an equilibrium (the arm
  angle is cyclic).  A linear controller asked to bring the arm back over
  radians in the moment of the catch would command more torque than the catch
  can spare (its theta1 gain times radians, against a limit of a fraction of
  a N.m) and drop the pendulum.

The torque is clipped to +-tau_max of the model (the plant's actuator, which
:meth:`PendulumParameters.model_estimate` keeps) in both modes, so the logged
torque is the applied one.

It declares ``full_circle = True`` (:mod:`controllers.protocol`): the master
does not end its run at |theta2| > pi/2, and theta2 reaches it unwrapped.

The catch controllers' designs
------------------------------
:func:`build_catch` makes them (:meth:`SwingUpController.from_scenario`):

* the catch LQR: Q = diag(0.003, 1, 0.001, 0.025), R = 40
  (:data:`CATCH_WEIGHTS`), a gentle design whose saturated basin is widest
  on the approach of the swing-up (tuned with the controller's settings,
  the defaults of :class:`SwingUpParameters`, on the swing-up preset of
  :data:`cosim.config.PRESETS`);
* the catch SMC variants take the demo preset's gains (:data:`CATCH_GAINS`:
  stable sliding dynamics).

May import only :mod:`furuta_model` and the standard library: the
controller FMU packages it (the LQR's design imports scipy inside its
function, :mod:`controllers.lqr`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import NamedTuple

from furuta_model import PendulumParameters, applied_torque, energy, mass_matrix, paper

from .gains import ControllerGains
from .lqr import LQR, LqrController, LqrWeights, design_gain
from .protocol import Column
from .smc import SlidingModeController, Variant

_NAN = float("nan")

#: Controller modes, as logged.
SWING, BALANCE = 0, 1

#: The swing-up's name (``--controller swingup``).
SWINGUP = "swingup"
#: The balancing controllers it may hand over to (``catch``): :func:`build_catch` makes them.
CATCH_NAMES = (LQR, Variant.SMC_ANN.value, Variant.SMC_SAT.value)
#: Weights of the catch LQR (module docstring).
CATCH_WEIGHTS = LqrWeights(q_theta1=0.003, q_theta2=1.0, q_omega1=0.001, q_omega2=0.025, r=40.0)
#: Gains of the catch SMC variants: the demo preset's (stable sliding dynamics).
CATCH_GAINS = ControllerGains(**paper.DEMO_GAINS)

# Bounds of the learnt kinetic scale rho [1] and of one update's factor: 15 %
# errors of m2 l1 l2 I1 I2 move the model's kinetic energy by up to ~30 %; an
# update is a correction of a few per cent, a bound keeps one bad apex harmless.
_SCALE_MIN, _SCALE_MAX = 0.5, 2.0
_SCALE_STEP_MIN, _SCALE_STEP_MAX = 0.8, 1.25


class SwingUpError(ValueError):
    """A swing-up setting is invalid; the message names it."""


def wrap_angle(angle: float) -> float:
    """``angle`` [rad] wrapped to (-pi, pi]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def _setting(default: float, unit: str, description: str, rule: str = "positive") -> float:
    return field(default=default, metadata={"unit": unit, "description": description, "rule": rule})


@dataclass(frozen=True)
class SwingUpParameters:
    """Settings of :class:`SwingUpController`; the defaults are the swing-up preset's.

    Tuned in closed loop on the swing-up preset (:data:`cosim.config.PRESETS`:
    torque limit 0.3 N.m, 2048-count encoders, 15 % model error); its study
    (``python -m cosim.studies.swingup_study``) shows what they achieve.

    Raises
    ------
    SwingUpError
        If a setting is not a finite number, is outside its rule (> 0, or
        >= 0 for the gains that may be switched off), or ``catch_angle`` is
        not below ``release_angle`` <= pi, or ``catch`` not one of
        :data:`CATCH_NAMES`.  The message names the setting.
    """

    k: float = _setting(10.0, "N.m/J", "energy gain (> 0 pumps energy in this model)")
    momentum_gain: float = _setting(
        2.5,
        "1/s",
        "gain k_p of the arm's angular momentum p1 (keeps the base from running away)",
        "nonnegative",
    )
    base_stiffness: float = _setting(
        0.007,
        "N.m/rad",
        "gain k_theta pulling the arm back towards theta1_ref while swinging",
        "nonnegative",
    )
    gamma: float = _setting(
        1.4, "1", "learning gain of the kinetic scale rho (0: rho = 1)", "nonnegative"
    )
    catch_angle: float = _setting(0.17, "rad", "hand over on entering this |wrap(theta2)|")
    energy_tolerance: float = _setting(0.02, "J", "... if |E - E_up| is below this")
    catch_rate: float = _setting(4.0, "rad/s", "... and |omega1| below this")
    release_angle: float = _setting(0.5, "rad", "swing again beyond this |wrap(theta2)|")
    catch: str = field(
        default=LQR,
        metadata={
            "unit": "",
            "rule": "name",
            "description": f"balancing controller it hands over to: {', '.join(CATCH_NAMES)}",
        },
    )

    def __post_init__(self) -> None:
        if self.catch not in CATCH_NAMES:
            raise SwingUpError(
                f"swing-up setting catch must be one of {', '.join(CATCH_NAMES)}, "
                f"got {self.catch!r}"
            )
        for f in fields(self):
            if f.metadata["rule"] == "name":
                continue
            value = getattr(self, f.name)
            unit = f.metadata["unit"]
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
            ):
                raise SwingUpError(
                    f"swing-up setting {f.name} must be a finite number [{unit}], got {value!r}"
                )
            if f.metadata["rule"] == "nonnegative" and value < 0.0:
                raise SwingUpError(
                    f"swing-up setting {f.name} must be >= 0 [{unit}], got {value!r}"
                )
            if f.metadata["rule"] == "positive" and value <= 0.0:
                raise SwingUpError(f"swing-up setting {f.name} must be > 0 [{unit}], got {value!r}")
        if self.release_angle > math.pi:
            raise SwingUpError(
                f"swing-up setting release_angle must be <= pi [rad], got {self.release_angle!r}"
            )
        if not self.catch_angle < self.release_angle:
            raise SwingUpError(
                f"swing-up setting catch_angle ({self.catch_angle!r} rad) must "
                f"be below release_angle ({self.release_angle!r} rad)"
            )


class SwingUpOutput(NamedTuple):
    """What :class:`SwingUpController` returns: the torque and the columns it logs."""

    tau: float  #: torque on the base [N.m], within +-tau_max
    energy_error: float = _NAN  #: E - E_up [J] (with rho = 1)
    mode: float = _NAN  #: SWING (0) or BALANCE (1)
    kinetic_scale: float = _NAN  #: the learnt kinetic scale rho [1]


def _torque(u) -> float:
    """The torque [N.m] of a balancing controller's output (a float or an object with tau)."""
    return float(u) if isinstance(u, (int, float)) else float(u.tau)


class SwingUpController:
    """Energy swing-up from hanging, caught by a balancing controller (protocol controller).

    Parameters
    ----------
    model : PendulumParameters
        The controller's model of the plant (estimated parameters; its
        ``tau_max`` is the actuator limit that the torque respects).
    catch : object
        The balancing controller: ``catch.step(y)`` returns a torque [N.m] or
        an object with ``tau``; ``catch.reset()`` is called at each catch if
        it has one.
    params : SwingUpParameters
    theta1_ref : float
        Base angle [rad] that ``base_stiffness`` pulls the arm towards.

    Attributes
    ----------
    full_circle : bool
        True: it handles the pendulum all the way round, the master does not
        end its run at |theta2| > pi/2 (:mod:`controllers.protocol`, rule 6).
    columns : tuple of Column
        What it logs besides the torque (:mod:`controllers.protocol`, rule 4).
    mode : int
        SWING or BALANCE.
    kinetic_scale : float
        The learnt scale rho of the model's kinetic energy [1].
    """

    Parameters = SwingUpParameters
    full_circle = True
    columns = (
        Column("energy_error", "J", "E - E_up of the swing-up's energy"),
        Column("mode", "1", "0 swinging, 1 balancing"),
        Column(
            "kinetic_scale", "1", "scale rho of the model's kinetic energy, learnt from the apexes"
        ),
    )

    def __init__(
        self,
        model: PendulumParameters,
        catch,
        params: SwingUpParameters = SwingUpParameters(),
        theta1_ref: float = 0.0,
    ):
        if not callable(getattr(catch, "step", None)):
            raise SwingUpError(f"the catch controller must have a step(y) method, got {catch!r}")
        if (
            isinstance(theta1_ref, bool)
            or not isinstance(theta1_ref, (int, float))
            or not math.isfinite(theta1_ref)
        ):
            raise SwingUpError(f"theta1_ref must be a finite number [rad], got {theta1_ref!r}")
        self.model = model
        self.catch = catch
        self.params = params
        self.theta1_ref = float(theta1_ref)
        #: E_up [J]: the energy at upright rest.
        self.energy_up = energy((0.0, 0.0, 0.0, 0.0), model)
        self._weight = model.m2 * model.g * model.l2
        self.reset()

    @classmethod
    def from_scenario(cls, scenario, params: SwingUpParameters | None = None, catch=None):
        """The controller of ``scenario``'s model, step and base set-point
        (``--controller swingup``).

        ``catch``: the balancing controller; by default the one ``params.catch``
        names, built by :func:`build_catch` for the scenario's controller model
        and step.  The catch sees theta1 relative to where it caught, so its
        set-point is 0.
        """
        params = SwingUpParameters() if params is None else params
        model = scenario.controller_model()
        if catch is None:
            catch = build_catch(params.catch, model, scenario.step)
        return cls(model, catch, params, scenario.theta1_ref)

    def reset(self) -> None:
        """Back to the start of a run: swinging, nothing learnt."""
        self.mode = SWING
        self.kinetic_scale = 1.0
        self.theta1_catch = 0.0
        self._braked = False
        self._previous = None  # (wrapped theta2, omega2) of the last swing step

    def swing_energy(self, y) -> tuple[float, float]:
        """(kinetic [J], potential [J]) parts of E = energy(y) - p1^2 / (2 M11) at ``y``.

        The kinetic part is (M22 - M12^2 / M11) omega2^2 / 2, the potential
        m2 g l2 cos(theta2), both of the controller's model (module docstring).
        """
        m11, m12, _ = mass_matrix(y[1], self.model)
        p1 = m11 * y[2] + m12 * y[3]
        potential = self._weight * math.cos(y[1])
        return energy(y, self.model) - p1 * p1 / (2.0 * m11) - potential, potential

    def _clip(self, tau: float) -> float:
        # The model's actuator limit is the plant's: the logged torque is the applied one.
        return applied_torque(tau, self.model)

    def _learn(self, wrapped: float, w2: float, theta2: float, kinetic: float) -> None:
        """Rescale the kinetic energy after an apex or a pass over the top (module docstring)."""
        if self._previous is None:
            return
        previous_angle, previous_rate = self._previous
        upper = abs(wrapped) < 0.5 * math.pi and abs(previous_angle) < 0.5 * math.pi
        # Relative to 2 m2 g l2, the kinetic energy at the bottom of the orbit through upright.
        gain = self.params.gamma / (2.0 * self._weight)
        if previous_rate * w2 < 0.0:  # an apex
            if upper and self._braked:
                shortfall = self._weight * (1.0 - math.cos(theta2))
                self.kinetic_scale *= max(_SCALE_STEP_MIN, 1.0 - gain * shortfall)
            self._braked = False
        elif upper and previous_angle * wrapped < 0.0:  # over the top
            excess = self.kinetic_scale * kinetic
            self.kinetic_scale *= min(_SCALE_STEP_MAX, 1.0 + gain * excess)
        self.kinetic_scale = min(_SCALE_MAX, max(_SCALE_MIN, self.kinetic_scale))

    def step(self, y) -> SwingUpOutput:
        """The torque [N.m] at the measured ``y`` = (theta1, theta2, omega1, omega2)."""
        theta1, theta2, w1, w2 = y
        p = self.params
        wrapped = wrap_angle(theta2)
        kinetic, potential = self.swing_energy(y)
        error = kinetic + potential - self.energy_up
        if self.mode == SWING:
            entering = self._previous is None or abs(self._previous[0]) >= p.catch_angle
            if (
                entering
                and abs(wrapped) < p.catch_angle
                and abs(error) < p.energy_tolerance
                and abs(w1) < p.catch_rate
            ):
                self.mode = BALANCE
                self.theta1_catch = theta1
                reset = getattr(self.catch, "reset", None)
                if callable(reset):
                    reset()
        elif abs(wrapped) > p.release_angle:
            self.mode = SWING
            self._braked = False
            self._previous = None
        if self.mode == BALANCE:
            tau = _torque(self.catch.step((theta1 - self.theta1_catch, wrapped, w1, w2)))
            return SwingUpOutput(self._clip(tau), error, BALANCE, self.kinetic_scale)
        self._learn(wrapped, w2, theta2, kinetic)
        self._previous = (wrapped, w2)
        pumping = self.kinetic_scale * kinetic + potential - self.energy_up
        if pumping > 0.0:
            self._braked = True
        # sgn(0) = +1: from rest at exactly hanging the first torque is a kick.
        direction = 1.0 if w2 * math.cos(theta2) >= 0.0 else -1.0
        m11, m12, _ = mass_matrix(theta2, self.model)
        p1 = m11 * w1 + m12 * w2
        tau = (
            self._clip(p.k * pumping * direction)
            - p.momentum_gain * p1
            - p.base_stiffness * (theta1 - self.theta1_ref)
        )
        return SwingUpOutput(
            self._clip(tau), energy_error=error, mode=SWING, kinetic_scale=self.kinetic_scale
        )


def build_catch(name: str, model: PendulumParameters, step: float):
    """The balancing controller ``name`` (one of :data:`CATCH_NAMES`) of ``model``.

    Parameters
    ----------
    name : str
        ``lqr`` (:data:`CATCH_WEIGHTS`) or an SMC variant (:data:`CATCH_GAINS`).
    model : PendulumParameters
        The controller's model.
    step : float
        Sampling period [s].
    """
    if name == LQR:
        return LqrController(design_gain(model, step, CATCH_WEIGHTS))
    return SlidingModeController(model, CATCH_GAINS, name, dt=step)
