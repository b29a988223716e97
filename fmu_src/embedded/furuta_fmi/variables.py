"""The declarative variable table of an FMU: one :class:`Variable` per FMI variable.

Each model folder (``fmu_src/embedded/furuta_fmus/<Model>/variables.py``) fills in one
:class:`VariableTable`; every edition of the model reads it: the pythonfmu
slaves register their variables from it, the build writes the
modelDescription's units, dependencies and initial unknowns from it, the
native edition generates its C tables from it, and the master takes its port
lists and the CLI its state flags from it.  Nothing else lists the variables.

Value references
----------------
An edition of FMI version V numbers the variables that V has
(:attr:`Variable.fmi_versions`) in table order, from 0: what pythonfmu and
pythonfmu3 do as the slave registers them, and what the native edition
writes.  Variables only some interfaces need (the state derivatives of Model
Exchange, :attr:`Variable.interfaces`) come last, so that an edition without
that interface has the same value references for all the others.

Standard library only (embedded in the FMUs).
"""

from __future__ import annotations

from dataclasses import dataclass

#: FMI type names of the table (FMI 2.0 spelling; FMI 3.0: Float64, Int32).
REAL, INTEGER = "Real", "Integer"
CAUSALITIES = ("parameter", "input", "output", "local", "independent")
VARIABILITIES = ("constant", "fixed", "tunable", "discrete", "continuous")
INITIALS = (None, "exact", "approx", "calculated")
#: The interfaces of FMI: a variable lists those that need it.
CO_SIMULATION, MODEL_EXCHANGE = "co-simulation", "model-exchange"
INTERFACES = (CO_SIMULATION, MODEL_EXCHANGE)
FMI3_TYPES = {REAL: "Float64", INTEGER: "Int32"}


class TableError(ValueError):
    """A variable table is inconsistent (a repeated name, an unknown dependency, ...)."""


@dataclass(frozen=True)
class Variable:
    """One variable of an FMU, as every edition declares it.

    Attributes
    ----------
    name : str
        The FMI name.
    causality, variability : str
        FMI causality and variability (:data:`CAUSALITIES`, :data:`VARIABILITIES`).
    description : str
        Its meaning; the modelDescription writes it with the unit appended
        (:attr:`documented_description`).
    unit : str
        FMI unit name (``""`` for a dimensionless Integer).
    start : float or int or None
        Start value; None for a calculated variable.
    type : str
        :data:`REAL` or :data:`INTEGER`.
    initial : str or None
        FMI ``initial`` where it is declared (None: the FMI default).
    depends_on : tuple of str or None
        For outputs and state derivatives: the inputs and states the value
        depends on directly (None: not declared, i.e. on everything).
    initializes : str or None
        For an initial-value parameter (``theta1_0``): the state it sets, whose
        output also follows it until initialization ends.
    derivative_of : str or None
        For a state derivative (``der(theta1)``): the state.
    computed_by : str or None
        For an output that is not a state (``tau_applied``): the function of the
        model package that computes it, whose arguments are named after the
        state (``x``), the inputs and the parameters (``p``); every edition
        calls it (the native one translates it).
    fmi_versions : tuple of int
        The FMI versions that have the variable (``time`` is FMI 3.0's only).
    interfaces : tuple of str
        The interfaces that need it (:data:`INTERFACES`).
    """

    name: str
    causality: str
    variability: str
    description: str
    unit: str = ""
    start: float | int | None = None
    type: str = REAL
    initial: str | None = None
    depends_on: tuple[str, ...] | None = None
    initializes: str | None = None
    derivative_of: str | None = None
    computed_by: str | None = None
    fmi_versions: tuple[int, ...] = (2, 3)
    interfaces: tuple[str, ...] = INTERFACES

    def __post_init__(self) -> None:
        for what, value, allowed in (
            ("causality", self.causality, CAUSALITIES),
            ("variability", self.variability, VARIABILITIES),
            ("initial", self.initial, INITIALS),
            ("type", self.type, (REAL, INTEGER)),
        ):
            if value not in allowed:
                raise TableError(
                    f"variable {self.name!r}: {what} {value!r} is not one of "
                    f"{', '.join(map(repr, allowed))}"
                )
        if not set(self.interfaces) <= set(INTERFACES) or not self.interfaces:
            raise TableError(f"variable {self.name!r}: interfaces {self.interfaces!r}")

    @property
    def documented_description(self) -> str:
        """The description as the modelDescription gives it: with ``[unit]`` when it has one."""
        return f"{self.description} [{self.unit}]" if self.unit else self.description

    @property
    def fmi3_type(self) -> str:
        """The FMI 3.0 type name (``Float64``, ``Int32``)."""
        return FMI3_TYPES[self.type]


@dataclass(frozen=True)
class VariableTable:
    """The variables of one model and what its modelDescription says of it.

    Attributes
    ----------
    model_identifier : str
        The FMU's model identifier and file name.
    description : str
        The model's description (FMI 2.0 Co-Simulation wording).
    variables : tuple of Variable
        In value-reference order (see the module docstring).
    default_experiment : tuple of float
        (startTime, stopTime, stepSize) [s].
    description_with_model_exchange : str or None
        The description of an edition that also offers Model Exchange (None:
        ``description``).
    """

    model_identifier: str
    description: str
    variables: tuple[Variable, ...]
    default_experiment: tuple[float, float, float]
    description_with_model_exchange: str | None = None

    def __post_init__(self) -> None:
        names = [v.name for v in self.variables]
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise TableError(f"{self.model_identifier}: variable {repeated[0]!r} is listed twice")
        known = set(names)
        restricted = False
        for v in self.variables:
            for ref in (*(v.depends_on or ()), v.initializes, v.derivative_of):
                if ref is not None and ref not in known:
                    raise TableError(
                        f"{self.model_identifier}: {v.name!r} names the unknown variable {ref!r}"
                    )
            if v.interfaces != INTERFACES:
                restricted = True
            elif restricted:
                raise TableError(
                    f"{self.model_identifier}: {v.name!r} follows a variable of "
                    f"fewer interfaces; those come last (module docstring)"
                )
        # Made once (the table is frozen): a slave looks them up for every variable.
        object.__setattr__(self, "_by_name", {v.name: v for v in self.variables})
        object.__setattr__(
            self,
            "_initial_values",
            {v.initializes: v.name for v in self.variables if v.initializes is not None},
        )
        object.__setattr__(
            self, "_start_values", {v.name: v.start for v in self.variables if v.start is not None}
        )

    def __getitem__(self, name: str) -> Variable:
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"{self.model_identifier} has no variable {name!r}") from None

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def __iter__(self):
        return iter(self.variables)

    # -- editions ------------------------------------------------------------

    def description_for(self, interfaces) -> str:
        """The model's description in an edition that offers ``interfaces``."""
        if MODEL_EXCHANGE in interfaces and self.description_with_model_exchange:
            return self.description_with_model_exchange
        return self.description

    def edition(self, fmi_version: int, interfaces=INTERFACES) -> tuple[Variable, ...]:
        """The variables of an FMU of ``fmi_version`` that offers ``interfaces``."""
        return tuple(
            v
            for v in self.variables
            if fmi_version in v.fmi_versions and set(v.interfaces) & set(interfaces)
        )

    def value_references(self, fmi_version: int) -> dict[str, int]:
        """Value reference of every variable of ``fmi_version``, by name."""
        return {v.name: i for i, v in enumerate(self.edition(fmi_version))}

    # -- views ---------------------------------------------------------------

    def names(
        self, causality: str | None = None, fmi_version: int = 2, interfaces=(CO_SIMULATION,)
    ) -> tuple[str, ...]:
        """Names of the variables of an edition (default FMI 2.0 Co-Simulation), by causality."""
        return tuple(
            v.name
            for v in self.edition(fmi_version, interfaces)
            if causality is None or v.causality == causality
        )

    @property
    def parameters(self) -> tuple[str, ...]:
        return self.names("parameter")

    @property
    def inputs(self) -> tuple[str, ...]:
        return self.names("input")

    @property
    def outputs(self) -> tuple[str, ...]:
        return self.names("output")

    @property
    def initial_values(self) -> dict[str, str]:
        """Initial-value parameter of each state that has one: ``{"theta1": "theta1_0", ...}``."""
        return dict(self._initial_values)

    @property
    def computed_outputs(self) -> dict[str, str]:
        """The model function of each computed output: ``{"tau_applied": "applied_torque"}``."""
        return {v.name: v.computed_by for v in self.variables if v.computed_by is not None}

    @property
    def derivatives(self) -> dict[str, str]:
        """State derivative of each continuous state: ``{"theta1": "der(theta1)", ...}``."""
        return {v.derivative_of: v.name for v in self.variables if v.derivative_of is not None}

    @property
    def units(self) -> dict[str, str]:
        """Unit of every variable that has one, by name."""
        return {v.name: v.unit for v in self.variables if v.unit}

    def start_values(self) -> dict[str, float | int]:
        """Start value of every variable that has one, by name."""
        return dict(self._start_values)

    def start_value(self, name: str):
        """The value a variable holds when a slave is made: its start value, or for a
        state the start value of the parameter that initializes it (else 0.0)."""
        return self._start_values.get(self._initial_values.get(name, name), 0.0)

    def direct_dependencies(self, fmi_version: int, interfaces) -> dict[str, list[str]]:
        """What each output (and, with Model Exchange, each derivative) depends on.

        FMI 2.0 Co-Simulation declares dependencies on inputs only (Sec. 4.2.1:
        the continuous states are not visible); with Model Exchange, and in
        FMI 3.0, they are on inputs and continuous states.
        """
        inputs = set(self.names("input", fmi_version, interfaces))
        states_too = fmi_version >= 3 or MODEL_EXCHANGE in interfaces
        out = {}
        for v in self.edition(fmi_version, interfaces):
            if v.causality == "output" or v.derivative_of is not None:
                deps = v.depends_on
                if deps is None:
                    raise TableError(
                        f"{self.model_identifier}: {v.name!r} declares no dependencies"
                    )
                out[v.name] = [d for d in deps if states_too or d in inputs]
        return out

    def initial_dependencies(self) -> dict[str, list[str]]:
        """For each output set by an initial-value parameter: that parameter."""
        return {
            state: [param]
            for state, param in self.initial_values.items()
            if self[state].causality == "output"
        }


__all__ = [
    "CAUSALITIES",
    "CO_SIMULATION",
    "INITIALS",
    "INTEGER",
    "INTERFACES",
    "MODEL_EXCHANGE",
    "REAL",
    "TableError",
    "VARIABILITIES",
    "Variable",
    "VariableTable",
]
