"""The variable table of the plant FMU ``FurutaPendulum``: the one list of its variables.

=============================  ===========  ==========================================
variables                      causality    from
=============================  ===========  ==========================================
``time`` (FMI 3.0 only)        independent  FMI 3.0 requires it
``m2 l1 l2 I1 I2 c1 c2 g``     parameter    the fields of
                                            :class:`furuta_model.PendulumParameters`
``theta1_0 ... omega2_0``      parameter    the state (:data:`furuta_model.STATE_INFO`),
                                            start: the paper's initial state
``tau``                        input        :data:`furuta_model.INPUT_INFO`
``theta1 ... omega2``          output       the state; continuous states in Model
                                            Exchange
``tau_applied``                output       the torque that acts: ``tau`` clipped to
                                            +-``tau_max``
                                            (:func:`furuta_model.applied_torque`)
``der(theta1) ... der(omega2)``local        Model Exchange only: the state derivatives
=============================  ===========  ==========================================

The state outputs depend on no input directly (no direct feedthrough), and
their initial values are the ``*_0`` parameters; ``tau_applied`` depends on
``tau`` directly.  The
derivatives' dependencies are those of :func:`furuta_model.dynamics`
(``tests`` check them against the equations).
"""

from __future__ import annotations

from furuta_fmi.variables import MODEL_EXCHANGE, Variable, VariableTable
from furuta_model import (
    INPUT_INFO,
    STATE_INFO,
    PendulumParameters,
    PendulumState,
    paper,
    parameter_info,
    parameter_names,
)

#: Unit of the time derivative of each state unit.
_PER_SECOND = {"rad": "rad/s", "rad/s": "rad/s2"}
#: The input the rates' derivatives depend on, besides the states.
(_TAU,) = INPUT_INFO
#: The output of the torque that acts on the base (the input, limited).
APPLIED_TORQUE = "tau_applied"


def _variables():
    yield Variable(
        "time", "independent", "continuous", "simulation time", unit="s", fmi_versions=(3,)
    )
    for name in parameter_names():
        info = parameter_info(name)
        yield Variable(
            name,
            "parameter",
            "fixed",
            f"{info['description']} ({info['symbol']})",
            unit=info["unit"],
            start=info["default"],
        )
    for name, value in zip(STATE_INFO, paper.INITIAL_STATE):
        unit, meaning = STATE_INFO[name]
        yield Variable(
            f"{name}_0",
            "parameter",
            "fixed",
            f"initial value of {meaning}",
            unit=unit,
            start=value,
            initializes=name,
        )
    unit_tau, meaning = INPUT_INFO[_TAU]
    yield Variable(_TAU, "input", "continuous", meaning, unit=unit_tau, start=0.0)
    for name, (unit, meaning) in STATE_INFO.items():
        yield Variable(
            name,
            "output",
            "continuous",
            meaning,
            unit=unit,
            initial="calculated",
            depends_on=(name,),
        )
    # The torque that acts: tau clipped to +-tau_max, a function of the input now.
    yield Variable(
        APPLIED_TORQUE,
        "output",
        "continuous",
        "torque applied to the base: tau clipped to +-tau_max",
        unit=unit_tau,
        initial="calculated",
        depends_on=(_TAU,),
        computed_by="applied_torque",
    )
    theta1, theta2, omega1, omega2 = STATE_INFO
    # d(theta)/dt = omega; d(omega)/dt depends on the angle of the pendulum, both
    # rates and the torque (Eq. 2; no term in theta1: the base is symmetric).
    depends = {
        theta1: (omega1,),
        theta2: (omega2,),
        omega1: (theta2, omega1, omega2, _TAU),
        omega2: (theta2, omega1, omega2, _TAU),
    }
    for name, (unit, _) in STATE_INFO.items():
        yield Variable(
            f"der({name})",
            "local",
            "continuous",
            f"time derivative of {name}",
            unit=_PER_SECOND[unit],
            depends_on=depends[name],
            derivative_of=name,
            interfaces=(MODEL_EXCHANGE,),
        )


TABLE = VariableTable(
    "FurutaPendulum",
    "Damped Furuta (rotary inverted) pendulum, torque on the base; "
    "fixed-step RK4 at 200 Hz inside each communication step",
    tuple(_variables()),
    (paper.START_TIME, paper.STOP_TIME, paper.STEP),
    description_with_model_exchange=(
        "Damped Furuta (rotary inverted) pendulum, torque on the base; "
        "Co-Simulation: fixed-step RK4 at 200 Hz inside each communication step; "
        "Model Exchange: the continuous states and their derivatives"
    ),
)


def start_values(params: PendulumParameters, x0: PendulumState) -> dict:
    """The FMU's parameter values for the plant ``params`` and the initial state ``x0``."""
    initial = TABLE.initial_values
    return {
        **{n: getattr(params, n) for n in parameter_names()},
        **{initial[n]: float(v) for n, v in zip(PendulumState._fields, x0)},
    }


__all__ = ["APPLIED_TORQUE", "TABLE", "start_values"]
