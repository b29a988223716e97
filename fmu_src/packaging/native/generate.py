"""Write the generated half of a native FMU: ``model_config.h`` and ``model.c``.

Two models are generated: the plant ``FurutaPendulum`` (:func:`plant_model`, here) and
the controller ``SmcAnnController`` (:func:`.controller.controller_model`); what the C
framework must know of a model's rules is data in them (``model.h``), written by
:func:`.model_code.write`.

Everything in the plant's comes from the one source of the model:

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
``MODEL_TIME_RELATIVE_TOLERANCE``      :mod:`furuta_fmi.lifecycle`
=====================================  =============================================

The controller's: its parameters, inputs and outputs from its variable table
(:data:`furuta_fmus.SmcAnnController.TABLE`), the validity rules and refusal
messages of its parameters taken from the Python controller (its
``build_model``, run on one invalid value at a time), its step rule from
``SmcAnnController/model.py``, and the control law, :func:`controllers.law.control`
with :mod:`controllers.rbf` and :func:`furuta_model.equations_of_motion`,
translated; the RBF weights are the model's (discrete) states.

The C FMI framework that uses them is ``fmu_src/framework/native/``
(``model.h`` is the interface between the two).
"""

from __future__ import annotations

import importlib
import inspect
from dataclasses import fields

from .controller import controller_model
from .model_code import (BUILTINS, PLANT_RULES, STRUCT, NativeModel, Parameter, range_rule,
                         with_refusals, write)
from .translate import DOUBLE, PARAMS, Source, TranslationError, Tuple, c_double, translate

#: The modules whose functions are translated.
MODEL_MODULES = ("furuta_model.dynamics", "furuta_model.integrator")
PREFIX = "furuta_"

# -- the plant ---------------------------------------------------------------------------

def _model_parts(model: str):
    """The table, the parameters dataclass and the plant's own constants."""
    package = importlib.import_module(f"furuta_fmus.{model}")
    plant = importlib.import_module(f"furuta_fmus.{model}.model")
    furuta_model = importlib.import_module("furuta_model")
    lifecycle = importlib.import_module("furuta_fmi.lifecycle")
    return package.TABLE, furuta_model, plant, lifecycle


def quantities(table):
    """The states (table order of the derivatives) and the inputs: (name, unit, start)."""
    starts = table.start_values()
    initial = table.initial_values
    states = [(s, table[s].unit, float(starts[initial[s]])) for s in table.derivatives]
    inputs = [(n, table[n].unit, float(table[n].start)) for n in table.inputs]
    return states, inputs


def variable_kinds(table, fmi_version: int, parameters, states, inputs):
    """(name, kind, index) of every variable of the FMI ``fmi_version`` edition, by value reference."""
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
            raise TranslationError(f"{table.model_identifier}: the native framework has no "
                                   f"kind of variable for {v.name!r} ({v.causality})")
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
            raise TranslationError(f"{fn.__qualname__}: no framework value for its argument "
                                   f"{name!r}")
    return args


def plant_model(model: str = "FurutaPendulum") -> NativeModel:
    """The plant ``model``: furuta_model's physics and its variable table."""
    table, fm, plant, lifecycle = _model_parts(model)
    params_class = fm.PendulumParameters
    names = [f.name for f in fields(params_class)]
    states, inputs = quantities(table)
    n = len(states)
    entries = {}
    computed = list(dict.fromkeys(table.computed_outputs.values()))
    for name in ("dynamics", "advance", "substep_count", *computed):
        entries[name] = _entry_args(getattr(fm, name), table, n, params_class)
    source = Source.of_modules(*MODEL_MODULES)
    fns, definitions = translate(
        source, [(name, [t for _, t in args]) for name, args in entries.items()],
        PREFIX, STRUCT)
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
        info = fm.parameter_info(name)
        param = Parameter(name, info["unit"], info["description"], float(info["default"]),
                          **range_rule(fm.RANGES[info["range"]]))
        parameters.append(with_refusals(param, problem(name), name))
    fmi = {v: [(*row, False) for row in variable_kinds(table, v, names, states, inputs)]
           for v in (2, 3)}
    rules = {**PLANT_RULES, "MODEL_N_OUTPUTS": str(len(table.computed_outputs)),
             "MODEL_MAX_SUBSTEP": c_double(fm.MAX_SUBSTEP),
             "MODEL_MAX_SUBSTEPS_PER_STEP": f"{int(plant.MAX_SUBSTEPS_PER_STEP)}LL",
             "MODEL_TIME_RELATIVE_TOLERANCE": c_double(fm.TIME_TOLERANCE)}
    functions = [
        "void model_derivatives(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        f"                       const struct {STRUCT} *p, double dx[MODEL_N_STATES])",
        "{", f"    {dynamics.name}({call['dynamics']}, dx);", "}", "",
        "void model_advance(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        f"                   const struct {STRUCT} *p, double step, double out[MODEL_N_STATES])",
        "{", f"    {advance.name}({call['advance']}, out);", "}", "",
        "void model_outputs(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        f"                   const struct {STRUCT} *p, double out[MODEL_N_OUTPUTS])",
        "{", "    (void)x; (void)u; (void)p;",
        *(f"    out[{i}] = {by_function[f].name}({call[f]});  /* {name} */"
          for i, (name, f) in enumerate(table.computed_outputs.items())),
        "}", "",
        "long long model_substep_count(double step)",
        "{", f"    return {substep_count.name}({call['substep_count']});", "}", "",
        "int model_output_problem(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        "                         const struct ModelParameters *p, char *buf, size_t size)",
        "{", "    (void)x; (void)u; (void)p; (void)size;",
        "    buf[0] = '\\0';  /* the plant's outputs exist at every state */", "    return 0;",
        "}", ""]
    return NativeModel(
        table.model_identifier, "furuta_model",
        [(name, fm.parameter_info(name)["unit"]) for name in names], parameters,
        [f"    p->{name} = values[{i}];" for i, name in enumerate(names)],
        states, inputs, fmi, rules, definitions, functions)


MODELS = {"FurutaPendulum": plant_model, "SmcAnnController": controller_model}


def generate(model: str = "FurutaPendulum") -> dict[str, str]:
    """``{"model_config.h": ..., "model.c": ...}`` for ``model``, from its Python."""
    if model not in MODELS:
        raise TranslationError(f"no native generator for the model {model!r}; known: "
                               f"{', '.join(MODELS)}")
    return write(MODELS[model](model))


__all__ = ["BUILTINS", "MODELS", "MODEL_MODULES", "NativeModel", "Parameter", "generate",
           "plant_model", "quantities", "variable_kinds", "write"]
