"""Physical parameters and state of the damped Furuta pendulum.

Every parameter is a field of :class:`PendulumParameters` with its unit, its
symbol in the paper and its meaning in the field metadata.  The FMU's parameter
list, the CLI's ``--plant NAME=VALUE`` option and the controller's model are all
generated from these fields, so a name exists in exactly one place.

State variables (see :mod:`furuta_model.dynamics` for the sign conventions):

========  =======  ===================================================
name      unit     meaning
========  =======  ===================================================
theta1    rad      base (arm) angle; positive sense opposite to the paper's
theta2    rad      pendulum angle from the upright position
omega1    rad/s    base angular rate, d(theta1)/dt
omega2    rad/s    pendulum angular rate, d(theta2)/dt
========  =======  ===================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import NamedTuple


class ParameterError(ValueError):
    """A physical parameter or an initial state is outside its valid range."""


class Range(NamedTuple):
    """A valid range of a parameter, as data: ``value > minimum`` (or ``>=``), finite or not.

    A C code generator reads these to emit the same test and the same refusal.
    """

    minimum: float  #: lower bound [unit of the parameter]
    inclusive: bool  #: the bound itself is valid (``>=``) or not (``>``)
    allow_inf: bool  #: +inf is valid (an absent limit)
    text: str  #: the rule as the refusal message states it

    def admits(self, value: float) -> bool:
        """True if ``value`` is in the range (NaN never is)."""
        if math.isnan(value) or (math.isinf(value) and not self.allow_inf):
            return False
        return value >= self.minimum if self.inclusive else value > self.minimum


#: The valid ranges by the name a field's ``range`` metadata gives.
RANGES = {
    "positive": Range(0.0, False, False, "> 0"),
    "nonnegative": Range(0.0, True, False, ">= 0"),
    "positive_or_inf": Range(0.0, False, True, "> 0 (inf: no limit)"),
}


def _param(
    default: float, unit: str, symbol: str, description: str, valid: str = "positive"
) -> float:
    """Dataclass field carrying the unit, symbol, meaning and valid range of a parameter.

    ``valid`` is a key of :data:`RANGES`, stored as the metadata's ``range``.
    """
    if valid not in RANGES:
        raise ValueError(f"unknown parameter range {valid!r}; known: {', '.join(RANGES)}")
    return field(
        default=default,
        metadata={"unit": unit, "symbol": symbol, "description": description, "range": valid},
    )


@dataclass(frozen=True)
class PendulumParameters:
    """Parameters of the damped Furuta pendulum, paper Sec. "Applied Example".

    The base mass m1 = 2.16 kg of the paper is not a field: it does not enter
    the equations of motion (Eq. 11), where the base enters through I1 only.

    The last four fields go beyond the paper (an actuator limit and Coulomb
    friction, see :mod:`furuta_model.dynamics`); their defaults are the
    paper's ideal plant, with which every result is the same as without them.

    Raises
    ------
    ParameterError
        If a value is outside the range its field's ``range`` metadata names
        (:data:`RANGES`): a mass, length, inertia, g or omega_c not finite and
        > 0, a damping or friction coefficient not finite and >= 0, tau_max
        not > 0 (inf is allowed, NaN is not).  The message names the field.
    """

    m2: float = _param(0.494, "kg", "m_2", "pendulum mass")
    l1: float = _param(0.05, "m", "l_1", "radius of the rotating base (pivot distance)")
    l2: float = _param(0.2, "m", "l_2", "pendulum centre-of-mass distance from its pivot")
    I1: float = _param(0.0027, "kg.m2", "I_1", "moment of inertia of the base about its axis Z1")
    I2: float = _param(
        0.0016, "kg.m2", "I_2", "moment of inertia of the pendulum about its axis Y2"
    )
    c1: float = _param(
        0.003, "N.m.s/rad", "c_1", "viscous damping of the base joint", valid="nonnegative"
    )
    c2: float = _param(
        0.001, "N.m.s/rad", "c_2", "viscous damping of the pendulum joint", valid="nonnegative"
    )
    g: float = _param(9.81, "m/s2", "g", "gravitational acceleration")
    # Beyond the paper, whose plant has neither (no symbol there): each default
    # switches its effect off, so that the paper's plant is the default one.
    tau_max: float = _param(
        math.inf,
        "N.m",
        "tau_max",
        "actuator torque limit, the applied torque is tau clipped to +-tau_max",
        valid="positive_or_inf",
    )
    fc1: float = _param(
        0.0, "N.m", "f_c1", "Coulomb friction torque of the base joint", valid="nonnegative"
    )
    fc2: float = _param(
        0.0, "N.m", "f_c2", "Coulomb friction torque of the pendulum joint", valid="nonnegative"
    )
    omega_c: float = _param(
        0.01, "rad/s", "omega_c", "rate scale of the smoothed friction fc tanh(omega / omega_c)"
    )

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"parameter {f.name} must be a real number, got {value!r}")
            valid = RANGES[f.metadata["range"]]
            # The finiteness message comes first where inf is no valid value (the
            # messages of the paper's fields, which tests and users know).
            if not valid.allow_inf and not math.isfinite(value):
                raise ParameterError(f"parameter {f.name} must be finite, got {value!r}")
            if not valid.admits(value):
                raise ParameterError(
                    f"parameter {f.name} ({f.metadata['description']}) must be {valid.text} "
                    f"[{f.metadata['unit']}], got {value!r}"
                )

    @property
    def pendulum_inertia_about_pivot(self) -> float:
        """I2 + m2 l2^2 [kg.m2], the constant entry M22 of the mass matrix."""
        return self.I2 + self.m2 * self.l2**2

    def with_values(self, **values: float) -> PendulumParameters:
        """Copy with some fields replaced; unknown names raise ParameterError."""
        unknown = sorted(set(values) - set(parameter_names()))
        if unknown:
            raise ParameterError(
                f"unknown plant parameter {unknown[0]!r}; known: {', '.join(parameter_names())}"
            )
        return replace(self, **values)

    def model_estimate(self, relative_error: float = 0.0, **errors: float) -> PendulumParameters:
        """The controller's model of this plant (paper: "15 % error in all parameters").

        Each of m2, l1, l2, I1 and I2 is multiplied by ``1 + relative_error``,
        or by ``1 + errors[name]`` where a per-parameter error is given; the
        other parameters of the model (:func:`model_parameter_names`: g, known
        exactly, and the torque limit tau_max and the friction's rate scale
        omega_c: the controller knows its actuator) are kept; the rest is
        :func:`controller_model`'s rule (the damping and the Coulomb friction
        are zero).
        """
        unknown = sorted(set(errors) - set(UNCERTAIN_PARAMETERS))
        if unknown:
            raise ParameterError(
                f"no model error for {unknown[0]!r}; uncertain parameters: "
                f"{', '.join(UNCERTAIN_PARAMETERS)}"
            )
        factors = {}
        for name in UNCERTAIN_PARAMETERS:
            e = errors.get(name, relative_error)
            if (
                isinstance(e, bool)
                or not isinstance(e, (int, float))
                or not math.isfinite(e)
                or e <= -1.0
            ):
                raise ParameterError(f"model error of {name} must be finite and > -1, got {e!r}")
            factors[name] = getattr(self, name) * (1.0 + e)
        return controller_model(
            **{n: factors.get(n, getattr(self, n)) for n in model_parameter_names()}
        )


#: Parameters the controller's model scales by (1 + param_error).
UNCERTAIN_PARAMETERS = ("m2", "l1", "l2", "I1", "I2")
#: The plant parameters the controller's model leaves out, zero in it: the damping c1,
#: c2 and the Coulomb friction fc1, fc2, the unmodelled dynamics that the neural
#: compensator has to learn.
UNMODELLED_PARAMETERS = ("c1", "c2", "fc1", "fc2")


def model_parameter_names() -> tuple[str, ...]:
    """The parameters of the controller's model, in field order: all but the unmodelled."""
    return tuple(n for n in parameter_names() if n not in UNMODELLED_PARAMETERS)


def controller_model(**values: float) -> PendulumParameters:
    """The controller's model with ``values`` of its parameters (:func:`model_parameter_names`).

    The one rule of the controller's model, which :meth:`PendulumParameters.model_estimate`
    (the Python master) and the controller FMU (its ``*_hat`` parameters) both follow: the
    parameters of :data:`UNMODELLED_PARAMETERS` are zero; a parameter not given keeps
    its default.

    Raises
    ------
    ParameterError
        On a name that is not one of the model's parameters, or an invalid value.
    """
    unknown = sorted(set(values) - set(model_parameter_names()))
    if unknown:
        raise ParameterError(
            f"{unknown[0]!r} is not a parameter of the controller's model; "
            f"its parameters: {', '.join(model_parameter_names())}"
        )
    return PendulumParameters(**values, **dict.fromkeys(UNMODELLED_PARAMETERS, 0.0))


def parameter_names() -> tuple[str, ...]:
    """Names of the fields of :class:`PendulumParameters`, in declaration order."""
    return tuple(f.name for f in fields(PendulumParameters))


def parameter_info(name: str) -> dict:
    """Unit, symbol, description and default of one parameter."""
    for f in fields(PendulumParameters):
        if f.name == name:
            return {"default": f.default, **f.metadata}
    raise ParameterError(f"unknown plant parameter {name!r}")


class PendulumState(NamedTuple):
    """State vector x of the pendulum; see the module docstring for units."""

    theta1: float = 0.0
    theta2: float = 0.0
    omega1: float = 0.0
    omega2: float = 0.0


#: Unit and description of each state variable, in state-vector order.
STATE_INFO = {
    "theta1": ("rad", "base angle theta_1 (positive direction opposite to the paper's theta_1)"),
    "theta2": ("rad", "pendulum angle theta_2 from upright (0 = upright)"),
    "omega1": ("rad/s", "base angular rate d(theta_1)/dt"),
    "omega2": ("rad/s", "pendulum angular rate d(theta_2)/dt"),
}


#: Unit and description of the input.
INPUT_INFO = {
    "tau": ("N.m", "actuator torque tau on the base, held over each step"),
}


def check_state(state: PendulumState, what: str = "initial state") -> PendulumState:
    """Return ``state`` as a PendulumState of floats or raise ParameterError naming the field."""
    values = []
    for name, value in zip(PendulumState._fields, state):
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            raise ParameterError(f"{what} {name} must be a finite number, got {value!r}")
        values.append(float(value))
    return PendulumState(*values)
