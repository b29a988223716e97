"""The variable table of the test model ``DampedOscillator``: the one list of its variables."""

from __future__ import annotations

from dataclasses import fields

from furuta_fmi.variables import MODEL_EXCHANGE, Variable, VariableTable

from .physics import OscillatorParameters

#: The states: (unit, meaning, initial value).
STATES = {"x": ("m", "position", 1.0), "v": ("m/s", "velocity", 0.0)}
_DERIVATIVE_UNIT = {"m": "m/s", "m/s": "m/s2"}


def _variables():
    yield Variable(
        "time", "independent", "continuous", "simulation time", unit="s", fmi_versions=(3,)
    )
    for f in fields(OscillatorParameters):
        yield Variable(
            f.name,
            "parameter",
            "fixed",
            f"{f.metadata['description']} ({f.metadata['symbol']})",
            unit=f.metadata["unit"],
            start=f.default,
        )
    for name, (unit, meaning, value) in STATES.items():
        yield Variable(
            f"{name}_0",
            "parameter",
            "fixed",
            f"initial value of {meaning}",
            unit=unit,
            start=value,
            initializes=name,
        )
    yield Variable(
        "F", "input", "continuous", "force on the mass, held over each step", unit="N", start=0.0
    )
    for name, (unit, meaning, _) in STATES.items():
        yield Variable(
            name,
            "output",
            "continuous",
            meaning,
            unit=unit,
            initial="calculated",
            depends_on=(name,),
        )
    depends = {"x": ("v",), "v": ("x", "v", "F")}
    for name, (unit, _, _) in STATES.items():
        yield Variable(
            f"der({name})",
            "local",
            "continuous",
            f"time derivative of {name}",
            unit=_DERIVATIVE_UNIT[unit],
            depends_on=depends[name],
            derivative_of=name,
            interfaces=(MODEL_EXCHANGE,),
        )


TABLE = VariableTable(
    "DampedOscillator",
    "Damped oscillator m x'' + c x' + k x = F; fixed-step RK4 at 1 kHz inside each "
    "communication step",
    tuple(_variables()),
    (0.0, 10.0, 0.01),
    description_with_model_exchange=(
        "Damped oscillator m x'' + c x' + k x = F; Co-Simulation: fixed-step RK4 at 1 kHz; "
        "Model Exchange: the continuous states and their derivatives"
    ),
)

__all__ = ["STATES", "TABLE"]
