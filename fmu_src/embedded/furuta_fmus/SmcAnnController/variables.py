"""The variable table of the controller FMU ``SmcAnnController``: the one list of its variables.

==============================  ==========  =========================================
variables                       causality   from
==============================  ==========  =========================================
``variant``                     parameter   :class:`controllers.Variant` (Integer)
``alpha_a ... eta``             parameter   :class:`controllers.ControllerGains`; start:
                                            the ``demo`` preset's gains
``theta1_ref``, ``sample_period``  parameter  the paper's set-point and step
``m2_hat ... I2_hat, g_hat,``   parameter   the controller's model, start: the plant's
``tau_max_hat``, ``omega_c_hat``            defaults with the paper's model error
``theta1 ... omega2``           input       the measured state (:data:`furuta_model.STATE_INFO`)
``tau``, ``s d_hat kappa``      output      the torque and the columns the controller
                                            logs (:attr:`SlidingModeController.columns`)
``time`` (FMI 3.0 only)         independent FMI 3.0 requires it (last: the other value
                                            references are those of FMI 2.0)
==============================  ==========  =========================================

The outputs depend directly on every input (a torque of the measured state).
"""

from __future__ import annotations

from furuta_fmi.variables import INTEGER, Variable, VariableTable
from furuta_model import (
    STATE_INFO,
    PendulumParameters,
    model_parameter_names,
    paper,
    parameter_info,
)

from controllers import ControllerGains, SlidingModeController, Variant, gain_info, gain_names

#: The FMU parameter of each parameter of the controller's model, by plant parameter name
#: (:func:`furuta_model.model_parameter_names`; :func:`furuta_model.controller_model`
#: builds the model from them, the unmodelled parameters zero).
MODEL_PARAMETERS = {name: f"{name}_hat" for name in model_parameter_names()}

_INPUTS = tuple(STATE_INFO)


def _variables():
    yield Variable(
        "variant",
        "parameter",
        "fixed",
        "controller variant: " + ", ".join(f"{v.code} {v.value}" for v in Variant),
        type=INTEGER,
        start=Variant.SMC_ANN.code,
    )
    for name in gain_names():
        info = gain_info(name)
        yield Variable(
            name,
            "parameter",
            "fixed",
            info["description"],
            unit=info["unit"],
            start=paper.DEMO_GAINS[name],
        )
    yield Variable(
        "theta1_ref",
        "parameter",
        "fixed",
        "constant base set-point theta1_ref",
        unit="rad",
        start=paper.THETA1_REF,
    )
    yield Variable(
        "sample_period",
        "parameter",
        "fixed",
        "sampling period = the only accepted communication step",
        unit="s",
        start=paper.STEP,
    )
    model = PendulumParameters().model_estimate(paper.MODEL_ERROR)
    for name, variable in MODEL_PARAMETERS.items():
        info = parameter_info(name)
        yield Variable(
            variable,
            "parameter",
            "fixed",
            f"controller's model of {info['description']} ({info['symbol']})",
            unit=info["unit"],
            start=getattr(model, name),
        )
    for name, (unit, meaning) in STATE_INFO.items():
        yield Variable(name, "input", "continuous", f"measured {meaning}", unit=unit, start=0.0)
    yield Variable(
        "tau",
        "output",
        "continuous",
        "torque on the base, Eq. (8)",
        unit="N.m",
        initial="calculated",
        depends_on=_INPUTS,
    )
    for column in SlidingModeController.columns:
        yield Variable(
            column.name,
            "output",
            "continuous",
            column.description,
            unit=column.unit,
            initial="calculated",
            depends_on=_INPUTS,
        )
    # FMI 3.0 requires it; last, so that every other value reference is the FMI 2.0 one
    yield Variable(
        "time", "independent", "continuous", "simulation time", unit="s", fmi_versions=(3,)
    )


TABLE = VariableTable(
    "SmcAnnController",
    "Sampled-data sliding mode controller (SMC, SMC+ANN) of the Furuta pendulum; "
    "tau depends directly on the measured state",
    tuple(_variables()),
    (paper.START_TIME, paper.STOP_TIME, paper.STEP),
)


def parameter_values(
    variant: Variant,
    gains: ControllerGains,
    theta1_ref: float,
    sample_period: float,
    model: PendulumParameters,
) -> dict:
    """The FMU's parameter values for a controller of ``variant`` with ``gains``, the
    set-point ``theta1_ref`` [rad], the period ``sample_period`` [s] and its plant
    ``model`` (the estimated parameters)."""
    return {
        "variant": Variant(variant).code,
        **{n: getattr(gains, n) for n in gain_names()},
        "theta1_ref": theta1_ref,
        "sample_period": sample_period,
        **{v: getattr(model, n) for n, v in MODEL_PARAMETERS.items()},
    }


__all__ = ["MODEL_PARAMETERS", "TABLE", "parameter_values"]
