"""Write the generated half of a native FMU: ``model_config.h`` and ``model.c``.

Two generators (:data:`GENERATORS`), chosen by the model folder's
``BUILD["native_source"]`` (:mod:`fmu_src.packaging.models`): a plant
(:func:`plant_model`, here: the physics package, the modules to translate and the
parameters dataclass are the ones the folder names; ``FurutaPendulum``'s are
``furuta_model``'s) and the controller ``SmcAnnController``
(:func:`.controller.controller_model`); what the C framework must know of a model's
rules is data in them (``model.h``), written by :func:`.model_code.write`.

Everything in ``FurutaPendulum``'s comes from the one source of the model:

=====================================  =============================================
generated                              from
=====================================  =============================================
``struct ModelParameters``,            the fields of
``MODEL_PARAMETERS`` (default, unit,   :class:`furuta_model.PendulumParameters`,
meaning, valid range)                  their metadata and :data:`furuta_model.RANGES`
``MODEL_STATES``, ``MODEL_INPUTS``,    the variable table
``MODEL_FMI2_VARIABLES``,              :data:`furuta_fmus.FurutaPendulum.TABLE`
``MODEL_FMI3_VARIABLES``               (value references = positions)
the physics: ``model_derivatives``,    :func:`furuta_model.dynamics`,
``model_advance``,                     :func:`furuta_model.advance` (with
``model_substep_count``                ``rk4_step``), :func:`furuta_model.substep_count`,
                                       translated by :mod:`.translate`
``MODEL_MAX_SUBSTEP``,                 :data:`furuta_model.MAX_SUBSTEP`,
``MODEL_MAX_SUBSTEPS_PER_STEP``,       ``furuta_fmus.FurutaPendulum.model``,
``MODEL_TIME_RELATIVE_TOLERANCE``      :mod:`furuta_model.grid`
the refusals: ``model_setup_problem``  the Python's rules, asked at values that break
(the ranges, the initial state),       each one (:func:`plant_rules`, with
``model_step_problem``,                :func:`.refusal_rules.probe_rules`):
``model_derivative_problem``,          ``read_setup`` and the hooks ``step_problem``,
``model_discard_problem``, with        ``derivative_problem`` and ``advance_model``
their messages                         of ``furuta_fmus.FurutaPendulum.model``
=====================================  =============================================

The controller's: its parameters, inputs and outputs from its variable table
(:data:`furuta_fmus.SmcAnnController.TABLE`), the validity rules and refusal
messages of its parameters taken from the Python controller (its
``build_model``, run on one invalid value at a time), its step rules asked of
``SmcAnnController/model.py``'s ``step_problem`` in the same way, and the control law,
:func:`controllers.law.control` with :mod:`controllers.rbf` and
:func:`furuta_model.equations_of_motion`, translated; the RBF weights are the model's
(discrete) states.

The C FMI framework that uses them is ``fmu_src/embedded/furuta_fmi/native/``
(``model.h`` is the interface between the two).
"""

from __future__ import annotations

import importlib
import inspect
import math
from dataclasses import fields
from types import SimpleNamespace

from .controller import controller_model
from .model_code import (
    BUILTINS,
    PLANT_RULES,
    STRUCT,
    NativeModel,
    Parameter,
    range_rule,
    with_refusals,
    write,
)
from .refusal_rules import Rule, Rules, probe_rules, time_rule
from .translate import DOUBLE, PARAMS, Source, TranslationError, Tuple, c_double, translate

PREFIX = "furuta_"

# -- the plant ---------------------------------------------------------------------------


def native_source(model: str) -> dict:
    """What the model folder ``model`` says its native C is generated from
    (``BUILD["native_source"]``, :mod:`fmu_src.packaging.models`)."""
    package = importlib.import_module(f"furuta_fmus.{model}")
    source = getattr(package, "BUILD", {}).get("native_source")
    if not source:
        raise TranslationError(f"{model}: its folder declares no native_source")
    return source


def _model_parts(model: str):
    """The table, the physics package, the parameters dataclass, the modules to translate,
    and the model folder's own constants (``<Model>/model.py``), as the folder names them."""
    source = native_source(model)
    table = importlib.import_module(f"furuta_fmus.{model}").TABLE
    plant = importlib.import_module(f"furuta_fmus.{model}.model")
    physics = importlib.import_module(source["package"])
    grid = importlib.import_module("furuta_model.grid")  # the one time rule
    return (
        table,
        physics,
        getattr(physics, source["parameters"]),
        tuple(source["modules"]),
        plant,
        grid,
    )


def parameter_info(params_class, name: str) -> dict:
    """Default, unit, symbol, description and range of the field ``name`` of the parameters
    dataclass (its metadata)."""
    for f in fields(params_class):
        if f.name == name:
            return {"default": f.default, **f.metadata}
    raise TranslationError(f"{params_class.__name__} has no field {name!r}")


def quantities(table):
    """The states (table order of the derivatives) and the inputs: (name, unit, start)."""
    starts = table.start_values()
    initial = table.initial_values
    states = [(s, table[s].unit, float(starts[initial[s]])) for s in table.derivatives]
    inputs = [(n, table[n].unit, float(table[n].start)) for n in table.inputs]
    return states, inputs


def variable_kinds(table, fmi_version: int, parameters, states, inputs):
    """(name, kind, index) of every variable of the FMI ``fmi_version`` edition, by value
    reference."""
    from furuta_fmi.variables import INTERFACES

    state_names = [s for s, _, _ in states]
    input_names = [n for n, _, _ in inputs]
    rows = []
    for v in table.edition(fmi_version, INTERFACES):
        if v.causality == "independent":
            rows.append((v.name, "VAR_TIME", -1))
        elif v.initializes is not None:
            rows.append((v.name, "VAR_START", state_names.index(v.initializes)))
        elif v.causality == "parameter":
            rows.append((v.name, "VAR_PARAMETER", parameters.index(v.name)))
        elif v.causality == "input":
            rows.append((v.name, "VAR_INPUT", input_names.index(v.name)))
        elif v.derivative_of is not None:
            rows.append((v.name, "VAR_DERIVATIVE", state_names.index(v.derivative_of)))
        elif v.name in state_names:
            rows.append((v.name, "VAR_STATE", state_names.index(v.name)))
        elif v.computed_by is not None:
            rows.append((v.name, "VAR_OUTPUT", list(table.computed_outputs).index(v.name)))
        else:
            raise TranslationError(
                f"{table.model_identifier}: the native framework has no "
                f"kind of variable for {v.name!r} ({v.causality})"
            )
    return rows


def _entry_args(fn, table, n_states: int, params_class):
    """The C arguments with which the framework calls the model function ``fn``."""
    args = []
    for name, p in inspect.signature(fn).parameters.items():
        if p.annotation in (params_class, params_class.__name__):
            args.append(("p", PARAMS))
        elif name in table.inputs:
            args.append((f"u[{table.inputs.index(name)}]", DOUBLE))
        elif name == "x":
            args.append(("x", Tuple(n_states)))
        elif name in ("step", "max_substep"):
            args.append((name if name == "step" else "MODEL_MAX_SUBSTEP", DOUBLE))
        else:
            raise TranslationError(
                f"{fn.__qualname__}: no framework value for its argument {name!r}"
            )
    return args


def plant_model(model: str) -> NativeModel:
    """The plant ``model``: the physics its folder names (``native_source``: the package
    with ``dynamics``, ``advance``, ``substep_count``, ``MAX_SUBSTEP``, ``RANGES`` and
    ``ParameterError``; the modules translated; the parameters dataclass) and its
    variable table."""
    table, fm, params_class, modules, plant, grid = _model_parts(model)
    names = [f.name for f in fields(params_class)]
    states, inputs = quantities(table)
    n = len(states)
    entries = {}
    computed = list(dict.fromkeys(table.computed_outputs.values()))
    for name in ("dynamics", "advance", "substep_count", *computed):
        entries[name] = _entry_args(getattr(fm, name), table, n, params_class)
    source = Source.of_modules(*modules)
    fns, definitions = translate(
        source, [(name, [t for _, t in args]) for name, args in entries.items()], PREFIX, STRUCT
    )
    dynamics, advance, substep_count = fns[:3]
    by_function = dict(zip(computed, fns[3:]))
    for fname, fn in by_function.items():
        if fn.result != DOUBLE:
            raise TranslationError(f"{fname}, which computes an output, must return one float")
    if dynamics.result != Tuple(n) or advance.result != Tuple(n):
        raise TranslationError(f"dynamics and advance must return {n} floats")
    call = {name: ", ".join(code for code, _ in args) for name, args in entries.items()}

    def problem(name):
        def check(value):
            try:
                params_class(**{name: value})
            except fm.ParameterError as exc:
                return str(exc)
            return ""

        return check

    parameters = []
    for name in names:
        info = parameter_info(params_class, name)
        param = Parameter(
            name,
            info["unit"],
            info["description"],
            float(info["default"]),
            **range_rule(fm.RANGES[info["range"]]),
        )
        parameters.append(with_refusals(param, problem(name), name))
    fmi = {
        v: [(*row, False) for row in variable_kinds(table, v, names, states, inputs)]
        for v in (2, 3)
    }
    rules = {
        **PLANT_RULES,
        "MODEL_N_OUTPUTS": str(len(table.computed_outputs)),
        "MODEL_MAX_SUBSTEP": c_double(fm.MAX_SUBSTEP),
        "MODEL_MAX_SUBSTEPS_PER_STEP": f"{int(plant.MAX_SUBSTEPS_PER_STEP)}LL",
        "MODEL_TIME_RELATIVE_TOLERANCE": c_double(grid.TIME_TOLERANCE),
    }
    functions = [
        "void model_derivatives(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        f"                       const struct {STRUCT} *p, double dx[MODEL_N_STATES])",
        "{",
        f"    {dynamics.name}({call['dynamics']}, dx);",
        "}",
        "",
        "void model_advance(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        f"                   const struct {STRUCT} *p, double step, double out[MODEL_N_STATES])",
        "{",
        f"    {advance.name}({call['advance']}, out);",
        "}",
        "",
        "void model_outputs(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        f"                   const struct {STRUCT} *p, double out[MODEL_N_OUTPUTS])",
        "{",
        "    (void)x; (void)u; (void)p;" + ("" if computed else " (void)out;"),
        *(
            f"    out[{i}] = {by_function[f].name}({call[f]});  /* {name} */"
            for i, (name, f) in enumerate(table.computed_outputs.items())
        ),
        "}",
        "",
        "long long model_substep_count(double step)",
        "{",
        f"    return {substep_count.name}({call['substep_count']});",
        "}",
        "",
        "int model_output_problem(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        "                         const struct ModelParameters *p, char *buf, size_t size)",
        "{",
        "    (void)x; (void)u; (void)p; (void)size;",
        "    buf[0] = '\\0';  /* the plant's outputs exist at every state */",
        "    return 0;",
        "}",
        "",
    ]
    return NativeModel(
        table.model_identifier,
        fm.__name__,
        [(name, parameter_info(params_class, name)["unit"]) for name in names],
        parameters,
        [f"    p->{name} = values[{i}];" for i, name in enumerate(names)],
        states,
        inputs,
        fmi,
        rules,
        definitions,
        functions,
        plant_rules(table, fm, params_class, plant, model, states, inputs),
    )


def plant_rules(table, fm, params_class, plant, model, states, inputs) -> Rules:
    """The plant's refusals, their messages asked of its Python (``model.py``'s hooks and
    ``read_setup``) at values that break them."""
    nan = math.nan
    state_names = [s for s, _, _ in states]
    input_names = [n for n, _, _ in inputs]
    starts = table.start_values()
    c_inputs = {n: f"u[{i}]" for i, n in enumerate(input_names)}
    at_rest = {n: 0.0 for n in input_names}
    hooks = getattr(plant, importlib.import_module(f"furuta_fmus.{model}").BUILD["model"])

    def setup(values):
        try:
            plant.read_setup(lambda name: values.get(name, starts[name]))
        except fm.ParameterError as exc:
            return str(exc)
        return ""

    initial_of = table.initial_values  # state -> its initial-value parameter
    initial = probe_rules(
        setup,
        {},
        [Rule(f"!isfinite(initial[{i}])", {initial_of[s]: nan}) for i, s in enumerate(state_names)],
        {initial_of[s]: f"initial[{i}]" for i, s in enumerate(state_names)},
        f"{table.model_identifier}'s initial values",
    )

    def step(v):
        slave = SimpleNamespace(own_time=v["own_time"], **{n: v[n] for n in input_names})
        return hooks.step_problem(slave, v["current_time"], v["step_size"])

    step_rules = probe_rules(
        step,
        {"current_time": 0.0, "step_size": fm.MAX_SUBSTEP, "own_time": 0.0, **at_rest},
        [
            Rule("!(step > 0.0 && isfinite(step))", {"step_size": nan}),
            Rule(
                "step > (double)MODEL_MAX_SUBSTEPS_PER_STEP * MODEL_MAX_SUBSTEP",
                {"step_size": 1e300},
            ),
            time_rule(),
            *(Rule(f"!isfinite({c_inputs[n]})", {n: nan}) for n in input_names),
        ],
        {"current_time": "current_time", "step_size": "step", "own_time": "own_time", **c_inputs},
        f"{table.model_identifier}'s doStep",
    )

    def derivatives(v):
        slave = SimpleNamespace(_params=params_class(), **v)
        return hooks.derivative_problem(slave, False)[0]

    derivative_rules = probe_rules(
        derivatives,
        at_rest,
        [Rule(f"!isfinite({c_inputs[n]})", {n: nan}) for n in input_names],
        c_inputs,
        f"{table.model_identifier}'s derivatives",
    )

    def discard(v):
        slave = SimpleNamespace(
            _params=params_class(), **{n: v[n] for n in (*state_names, *input_names)}
        )
        return hooks.advance_model(slave, v["current_time"], fm.MAX_SUBSTEP)

    finite = " && ".join(f"isfinite(x[{i}])" for i in range(len(state_names)))
    discard_rules = probe_rules(
        discard,
        {"current_time": 0.0, **dict.fromkeys(state_names, 0.0), **at_rest},
        [
            Rule(
                f"!({finite})",
                {
                    state_names[0]: nan,
                    "current_time": 1.25,
                    **{n: 0.375 + i for i, n in enumerate(input_names)},
                },
            )
        ],
        {"current_time": "current_time", **c_inputs},
        f"{table.model_identifier}'s step",
    )
    return Rules(initial, step_rules, derivative_rules, discard_rules)


#: The native generators by the name a model folder's ``native_source`` gives.
GENERATORS = {"plant": plant_model, "controller": controller_model}


def generate(model: str) -> dict[str, str]:
    """``{"model_config.h": ..., "model.c": ...}`` for ``model``, from its Python (the
    generator its folder names)."""
    name = native_source(model).get("generator")
    if name not in GENERATORS:
        raise TranslationError(
            f"{model}: no native generator {name!r}; known: {', '.join(GENERATORS)}"
        )
    return write(GENERATORS[name](model))


__all__ = [
    "BUILTINS",
    "GENERATORS",
    "NativeModel",
    "Parameter",
    "generate",
    "native_source",
    "parameter_info",
    "plant_model",
    "quantities",
    "variable_kinds",
    "write",
]
