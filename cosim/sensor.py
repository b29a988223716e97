"""What the controller measures: encoder counts, noise and rates estimated from the angles.

A real rig measures the two angles with incremental encoders and has no rate
sensor; the controller sees

=========  ==============================================================
theta1_m   q round((theta1 + n1) / q), q = 2 pi / encoder_counts [rad]
theta2_m   q round((theta2 + n2) / q)
omega1_m   the filtered difference of theta1_m (below) [rad/s]
omega2_m   the filtered difference of theta2_m
=========  ==============================================================

with n1, n2 independent Gaussian noise of standard deviation ``noise_std``
[rad] (zero without it; the angle without quantisation when
``encoder_counts`` is 0).  With all three settings at 0 (the defaults) the
sensor is the identity, the rates included: the controller sees the exact
state (the paper's case).  Any one of them on makes it a sensor model, whose
rates are always estimated from the angles: a rig has no rate sensor, and a
rate filter asked for alone filters the difference of exact angles.

The master (:mod:`cosim.loop`) puts it in front of the controller
(:meth:`Sensor.feed`): it applies it to what the controller sees, never to the
logged true state.  As a controller logs its ``columns``, the sensor logs its
own (:attr:`Sensor.columns`): a sensor model the measured angles
``theta1_meas`` and ``theta2_meas`` (:data:`MEASURED`), the identity sensor
nothing, and it is not called at all: the controller's step is fed the
outputs themselves.

Choices
-------
* **Quantisation to the nearest count.**  An encoder's count changes at the
  edges of its lines; reporting the nearest count (the half-count offset a
  rig's software adds at power-on) makes the error zero-mean within +-q/2.
  The noise is added before the quantisation: it stands for what the encoder
  itself sees (vibration of the shaft, electrical jitter of an edge), and the
  reading stays on the count grid, as a real encoder's does.
* **Rates** by the first-order filtered difference at the communication step h::

      omega_k = a omega_{k-1} + (1 - a) (theta_k - theta_{k-1}) / h,   a = exp(-h / rate_filter)

  This is the exact discretisation of the filter 1 / (rate_filter s + 1)
  acting on the derivative of the angle interpolated linearly between samples
  (the angle's derivative is then (theta_k - theta_{k-1}) / h over each step):
  its pole is that of the continuous filter at any h, and its step response
  at the samples is the continuous one, 1 - exp(-t / rate_filter).  The
  backward-Euler alternative a = rate_filter / (rate_filter + h) is only a
  first-order approximation of that pole.  DC gain 1 (the coefficients sum to
  1): a constant rate is measured exactly, and a rate ramp (angle parabola) is
  followed with the lag h / 2 + h a / (1 - a) (the difference's h / 2 plus the
  filter's, ~rate_filter).  ``rate_filter = 0`` gives a = 0, the raw
  difference.  The estimate starts at rest (omega_0 = 0): a rig starts from
  rest, and so do the presets.
* **Noise from** ``random.Random(seed)``: the standard library is enough (the
  sensor may go where the controller goes, into an FMU), a scalar sample costs
  a fraction of a numpy call, and ``random()``'s sequence for an integer seed
  is guaranteed to stay the same across Python versions.  The normal samples
  are drawn by the Box-Muller transform written here on ``random()``
  (``random.gauss`` carries no such guarantee), so a seed gives the same
  measurements on every Python.

Standard library only (plain floats, ``math``, ``random``; :class:`controllers.Column`
names the measured columns).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field, fields

from furuta_model import paper

from controllers.protocol import Column

#: The CSV columns of a run with a sensor model, after the controller's: the measured angles.
MEASURED = (
    Column("theta1_meas", "rad", "theta1_m: the base angle as the controller sees it"),
    Column("theta2_meas", "rad", "theta2_m: the pendulum angle as the controller sees it"),
)
#: Their names.
MEASURED_COLUMNS = tuple(c.name for c in MEASURED)


class SensorError(ValueError):
    """A sensor setting is invalid; the message names it."""


def _setting(default, unit: str, description: str):
    return field(default=default, metadata={"unit": unit, "description": description})


@dataclass(frozen=True)
class SensorParameters:
    """The sensor's settings; the defaults are the exact sensor of the paper.

    Raises
    ------
    SensorError
        If ``encoder_counts`` is not a whole number >= 0 (0: no quantisation),
        ``noise_std`` or ``rate_filter`` not finite and >= 0, or ``noise_seed`` not
        a whole number.  The message names the setting.
    """

    encoder_counts: int = _setting(
        0, "1", "encoder counts per revolution of each joint (0: the angle is not quantised)"
    )
    noise_std: float = _setting(0.0, "rad", "standard deviation of the angle noise")
    rate_filter: float = _setting(
        0.0, "s", "time constant of the rate estimate's first-order filter (0: the raw difference)"
    )
    noise_seed: int = _setting(0, "1", "seed of the noise (random.Random)")

    def __post_init__(self) -> None:
        for name in ("encoder_counts", "noise_seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise SensorError(f"sensor setting {name} must be a whole number, got {value!r}")
        if self.encoder_counts < 0:
            raise SensorError(
                f"sensor setting encoder_counts must be >= 0 (0: no quantisation), "
                f"got {self.encoder_counts!r}"
            )
        for name in ("noise_std", "rate_filter"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or value < 0.0
            ):
                raise SensorError(
                    f"sensor setting {name} must be finite and >= 0 [{_unit(name)}], got {value!r}"
                )

    @property
    def is_exact(self) -> bool:
        """True without counts, noise and rate filter: the sensor passes the state through."""
        return self.encoder_counts == 0 and self.noise_std == 0.0 and self.rate_filter == 0.0

    @property
    def count_step(self) -> float:
        """The quantisation step 2 pi / encoder_counts [rad] (0.0 without counts)."""
        return 2.0 * math.pi / self.encoder_counts if self.encoder_counts else 0.0


def _unit(name: str) -> str:
    return next(f.metadata["unit"] for f in fields(SensorParameters) if f.name == name)


def filter_coefficient(rate_filter: float, step: float) -> float:
    """a = exp(-step / rate_filter) of the rate filter [1]; 0 for rate_filter = 0."""
    return math.exp(-step / rate_filter) if rate_filter > 0.0 else 0.0


def quantise(angle: float, count_step: float) -> float:
    """``angle`` [rad] to the nearest multiple of ``count_step`` [rad] (unchanged for 0)."""
    if count_step == 0.0:
        return angle
    return count_step * math.floor(angle / count_step + 0.5)


class Sensor:
    """The measurement the controller sees at each communication point, in time order.

    Parameters
    ----------
    params : SensorParameters
    step : float
        Communication step h [s]: the time between two calls of :meth:`measure`.

    Raises
    ------
    SensorError
        If ``step`` is not finite and > 0.
    """

    def __init__(self, params: SensorParameters = SensorParameters(), step: float = paper.STEP):
        if (
            isinstance(step, bool)
            or not isinstance(step, (int, float))
            or not (math.isfinite(step) and step > 0.0)
        ):
            raise SensorError(f"sensor step must be finite and > 0 [s], got {step!r}")
        self.params = params
        self.step = float(step)
        self._a = filter_coefficient(params.rate_filter, self.step)
        self._q = params.count_step
        #: The columns the sensor logs after the controller's (:class:`controllers.Column`):
        #: the measured angles, none for the identity.
        self.columns = () if params.is_exact else MEASURED
        self.reset()

    def feed(self, step, read):
        """The controller's ``step(y)`` fed with this sensor's measurement of ``y``, and
        ``read(out)`` of its torque and logged columns followed by the sensor's
        :attr:`columns`: the pair ``(step, read)`` the master calls at each point.

        The identity sensor measures and logs nothing: ``step`` and ``read`` themselves.
        """
        if not self.columns:
            return step, read
        measure = self.measure

        def measured_step(y):
            return step(measure(y))

        def measured_read(out):
            m = self._last
            return (*read(out), m[0], m[1])

        return measured_step, measured_read

    def reset(self) -> None:
        """Start again as at t = 0: the noise from its seed, the rate estimate at rest."""
        self._rng = random.Random(self.params.noise_seed)
        self._last = None
        self._previous = None
        self._rates = (0.0, 0.0)

    def _normal_pair(self) -> tuple[float, float]:
        """Two independent standard normal samples (Box-Muller on random())."""
        # 1 - random() is in (0, 1]: the logarithm is finite.
        radius = math.sqrt(-2.0 * math.log(1.0 - self._rng.random()))
        angle = 2.0 * math.pi * self._rng.random()
        return radius * math.cos(angle), radius * math.sin(angle)

    def measure(self, x) -> tuple[float, float, float, float]:
        """The measured (theta1 [rad], theta2 [rad], omega1 [rad/s], omega2 [rad/s]) of state ``x``.

        Called once per communication point, in order: the rates are estimated
        from the previous call's angles.
        """
        if self.params.is_exact:
            return tuple(x)
        theta1, theta2 = x[0], x[1]
        if self.params.noise_std:
            n1, n2 = self._normal_pair()
            theta1 += self.params.noise_std * n1
            theta2 += self.params.noise_std * n2
        m1, m2 = quantise(theta1, self._q), quantise(theta2, self._q)
        if self._previous is not None:
            a, h = self._a, self.step
            p1, p2 = self._previous
            r1, r2 = self._rates
            self._rates = (a * r1 + (1.0 - a) * (m1 - p1) / h, a * r2 + (1.0 - a) * (m2 - p2) / h)
        self._previous = (m1, m2)
        self._last = (m1, m2, *self._rates)
        return self._last
