"""The paper's experiment, Sec. "Applied Example": the one place of its numbers.

The FMUs' default start values, the master's ``paper`` and ``demo`` presets,
the sweeps and the report all read them from here.  The plant's own
parameters (masses, lengths, inertias, damping) are the defaults of
:class:`furuta_model.PendulumParameters`; what is here is the rest of the run.

``INITIAL_STATE``
    theta1 = 0 and theta2 = 0.4 rad, at rest ("0 deg for the rotation base and
    approximately 23 deg for the pendulum").
``GAINS``
    The published gains alpha_a ... eta of the sliding mode controller.
``MODEL_ERROR``
    0.15: "a 15 % error in all simulation parameters" of the controller's model
    (m2 l1 l2 I1 I2; g is known, the damping unmodelled).
``THETA1_REF``
    0 rad: the base is regulated to its initial angle.
``START_TIME``, ``STOP_TIME``, ``STEP``
    0 s to 10 s (Fig. 3) at the controller's 100 Hz, the communication step.
``PLANT_STEP``
    5 ms: the plant's internal RK4 step ("200 Hz for the system dynamics").
``DEMO_INITIAL_STATE``, ``DEMO_GAINS``
    Not the paper's: the ``demo`` preset's initial state, theta2(0) = 0.2 rad,
    and its gain lambda_u = 3, where the sliding dynamics are stable.

Standard library only: this module is embedded in the FMUs.
"""

from __future__ import annotations

from .parameters import PendulumState

#: Initial state [rad, rad, rad/s, rad/s]: "0 deg for the rotation base and
#: approximately 23 deg for the pendulum" (0.4 rad = 22.9 deg), at rest.
INITIAL_STATE = PendulumState(theta1=0.0, theta2=0.4, omega1=0.0, omega2=0.0)

#: The published gains of the sliding mode controller (units in
#: :class:`controllers.ControllerGains`).
GAINS = {
    "alpha_a": 0.1,
    "alpha_u": 1.0,
    "lambda_a": 0.1,
    "lambda_u": 1.0,
    "phi": 0.4,
    "psi": 0.4,
    "zeta": 0.1,
    "delta": 0.5,
    "eta": 200.0,
}

#: Relative error of the controller's model parameters m2 l1 l2 I1 I2 [1].
MODEL_ERROR = 0.15

#: Base set-point [rad]: the tracking error of Sec. 2 with a constant reference.
THETA1_REF = 0.0

#: Experiment times [s]: the run of Fig. 3 at the controller's 100 Hz.
START_TIME, STOP_TIME, STEP = 0.0, 10.0, 0.01

#: Internal step of the plant's RK4 [s]: "200 Hz for the system dynamics".
PLANT_STEP = 0.005

#: The ``demo`` preset, not the paper's: the published gains make the linearised
#: sliding dynamics only marginally stable, so that every variant diverges from
#: 0.4 rad; with lambda_u = 3 and theta2(0) = 0.2 rad the comparison of the
#: paper can be made.
DEMO_INITIAL_STATE = INITIAL_STATE._replace(theta2=0.2)
DEMO_GAINS = {**GAINS, "lambda_u": 3.0}

__all__ = [
    "DEMO_GAINS",
    "DEMO_INITIAL_STATE",
    "GAINS",
    "INITIAL_STATE",
    "MODEL_ERROR",
    "PLANT_STEP",
    "START_TIME",
    "STEP",
    "STOP_TIME",
    "THETA1_REF",
]
