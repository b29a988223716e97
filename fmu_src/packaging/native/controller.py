"""The generated half of the native controller ``SmcAnnController``: :func:`controller_model`.

Its parameters, inputs and outputs come from its variable table
(:data:`furuta_fmus.SmcAnnController.TABLE`); the validity rules and refusal messages
of its parameters from the Python controller (its ``build_model``, run on one invalid
value at a time); its step rules, with their messages, asked of
``SmcAnnController/model.py``'s ``step_problem`` at values that break each one; the control law,
:func:`controllers.law.control` with :mod:`controllers.rbf` and
:func:`furuta_model.equations_of_motion`, translated by :mod:`.translate`.  The RBF
weights are the model's (discrete) states.
"""

from __future__ import annotations

import importlib
import inspect
from dataclasses import fields
from types import SimpleNamespace

from .model_code import (
    GAIN_RULES,
    STRUCT,
    NativeModel,
    Parameter,
    printf_format,
    range_rule,
    with_refusals,
)
from .refusal_rules import Rule, Rules, probe_rules, time_rule
from .translate import (
    DOUBLE,
    INT,
    PARAMS,
    Source,
    TranslationError,
    Tuple,
    c_double,
    c_string,
    translate,
)

#: The modules whose functions are translated.
CONTROLLER_MODULES = ("furuta_model.dynamics", "controllers.rbf", "controllers.law")


def controller_model(model: str) -> NativeModel:
    """The sampled-data controller ``model``: controllers.law and its variable table."""
    package = importlib.import_module(f"furuta_fmus.{model}")
    hooks = importlib.import_module(f"furuta_fmus.{model}.model")
    ctl = importlib.import_module("controllers")
    law = importlib.import_module("controllers.law")
    rbf = importlib.import_module("controllers.rbf")
    fm = importlib.import_module("furuta_model")
    table = package.TABLE
    hats = package.MODEL_PARAMETERS  # plant name -> FMU parameter
    plant_names = [f.name for f in fields(fm.PendulumParameters)]
    gains = list(ctl.gain_names())
    # The order of the Python's checks: the model (PendulumParameters, field order), the
    # gains (ControllerGains), the variant, the sampling period, the set-point.
    settings = list(hooks.SETTINGS_CHECKED)
    order = [hats[n] for n in plant_names if n in hats] + gains + settings
    if sorted(order) != sorted(table.parameters):
        raise TranslationError(
            f"{model}: the parameters {sorted(table.parameters)} are not "
            f"the ones the generator checks {sorted(order)}"
        )
    starts = {name: table[name].start for name in table.parameters}

    def problem(name):
        def check(value):
            return hooks.ControllerModel.build_model(SimpleNamespace(**{**starts, name: value}))

        return check

    from furuta_fmi.variables import INTEGER, INTERFACES

    plant_of = {v: n for n, v in hats.items()}
    parameters = []
    for name in order:
        var = table[name]
        if name in plant_of:
            rule = range_rule(fm.RANGES[fm.parameter_info(plant_of[name])["range"]])
        elif name in gains:
            rule = GAIN_RULES[ctl.gain_info(name)["rule"]]
        elif var.type == INTEGER:  # the variant's code (controllers.Variant.from_code)
            rule = dict(minimum=0.0, maximum=float(len(ctl.Variant) - 1), integer=True)
        elif name == hooks.PERIOD_PARAMETER:  # SlidingModeController's dt
            rule = dict(minimum=0.0, inclusive=False)
        else:  # the set-point: any finite value
            rule = {}
        param = Parameter(name, var.unit or "", var.description, float(var.start), **rule)
        parameters.append(with_refusals(param, problem(name), plant_of.get(name, name)))
    index = {p.name: i for i, p in enumerate(parameters)}
    struct = [(n, fm.parameter_info(n)["unit"]) for n in plant_names] + [
        (n, table[n].unit or "1") for n in (*gains, *settings)
    ]
    assign = []
    for n in plant_names:
        if n in hats:
            assign.append(f"    p->{n} = values[{index[hats[n]]}];  /* {hats[n]} */")
        elif n in fm.UNMODELLED_PARAMETERS:
            assign.append(f"    p->{n} = 0.0;  /* not in the controller's model */")
        else:
            assign.append(f"    p->{n} = {c_double(fm.parameter_info(n)['default'])};")
    assign += [f"    p->{n} = values[{index[n]}];" for n in (*gains, *settings)]

    n_weights = len(rbf.CENTRE_FRACTIONS)
    states = [(f"w{j + 1}", "rad/s", 0.0) for j in range(n_weights)]
    inputs = [(n, table[n].unit, float(table[n].start)) for n in table.inputs]
    n_out = len(law.OUTPUTS)

    def argument(fn, name, param):
        """The C value the framework passes for the law's argument ``name``."""
        if param.annotation in ("ControllerGains", "PendulumParameters"):
            return "p", PARAMS  # one struct holds the gains and the model
        if name == "x":
            return "u", Tuple(len(inputs))  # the measured state: the inputs
        if name == "weights":
            return "x", Tuple(n_weights)  # the RBF weights: the model's states
        if name == "dt":
            return f"p->{hooks.PERIOD_PARAMETER}", DOUBLE
        if name in table.parameters:
            return (
                (f"(long long)p->{name}", INT)
                if table[name].type == INTEGER
                else (f"p->{name}", DOUBLE)
            )
        raise TranslationError(
            f"controllers.law.{fn}: no framework value for its argument {name!r}"
        )

    entries = {
        fn: [argument(fn, a, p) for a, p in inspect.signature(getattr(law, fn)).parameters.items()]
        for fn in ("control", "problem")
    }
    fns, definitions = translate(
        Source.of_modules(*CONTROLLER_MODULES),
        [(name, [t for _, t in args]) for name, args in entries.items()],
        "smc_",
        STRUCT,
    )
    control, check = fns
    if control.result != Tuple(n_out + n_weights) or check.result != INT:
        raise TranslationError(
            "controllers.law.control must return the outputs and the "
            "weights, controllers.law.problem an int"
        )
    call = {name: ", ".join(code for code, _ in args) for name, args in entries.items()}

    fmi = {}
    for version in (2, 3):
        rows = []
        for v in table.edition(version, INTERFACES):
            if v.causality == "independent":
                rows.append((v.name, "VAR_TIME", -1, False))
            elif v.causality == "parameter":
                rows.append((v.name, "VAR_PARAMETER", index[v.name], v.type == INTEGER))
            elif v.causality == "input":
                rows.append((v.name, "VAR_INPUT", table.inputs.index(v.name), False))
            elif v.causality == "output" and v.name in law.OUTPUTS:
                rows.append((v.name, "VAR_OUTPUT", law.OUTPUTS.index(v.name), False))
            else:
                raise TranslationError(
                    f"{model}: the native framework has no kind of "
                    f"variable for {v.name!r} ({v.causality})"
                )
        fmi[version] = rows

    period = index[hooks.PERIOD_PARAMETER]

    def step(v):
        slave = SimpleNamespace(
            own_time=v["own_time"], _evaluate=lambda: True, **{hooks.PERIOD_PARAMETER: v["period"]}
        )
        return hooks.ControllerModel.step_problem(slave, v["current_time"], v["step_size"])

    step_rules = probe_rules(
        step,
        {
            "current_time": 0.0,
            "step_size": starts[hooks.PERIOD_PARAMETER],
            "own_time": 0.0,
            "period": starts[hooks.PERIOD_PARAMETER],
        },
        [
            Rule(
                f"!(fabs(step - values[{period}]) <= {c_double(fm.TIME_TOLERANCE)} "
                f"* values[{period}])",
                {"step_size": 0.0125, "period": 0.0375},
            ),
            time_rule(),
        ],
        {
            "current_time": "current_time",
            "step_size": "step",
            "own_time": "own_time",
            "period": f"values[{period}]",
        },
        f"{model}'s doStep",
    )
    rules = {
        "MODEL_N_OUTPUTS": str(n_out),
        "MODEL_MODEL_EXCHANGE": "0",
        "MODEL_STEP_NEEDS_OUTPUTS": "1",
        "MODEL_NO_OUTPUT_REFUSAL": c_string(hooks.NO_OUTPUT_MESSAGE),
        "MODEL_OUTPUTS_BEFORE_START": "0",
        "MODEL_OUTPUTS_SAMPLED": "1",
        "MODEL_HAS_INTEGERS": "1",
        "MODEL_TIME_RELATIVE_TOLERANCE": c_double(fm.TIME_TOLERANCE),
    }

    cases = []
    for code, template in sorted(law.PROBLEMS.items()):
        fmt, used = printf_format(template, ("x", *law.OUTPUTS))
        args = []
        for name in used:
            if name == "x":
                args += [f"pyrepr(u[{i}], r[{len(args) + i}])" for i in range(len(inputs))]
                fmt = fmt.replace("%s", "(" + ", ".join(["%\1"] * len(inputs)) + ")", 1)
            else:
                args.append(f"pyrepr(out[{law.OUTPUTS.index(name)}], r[{len(args)}])")
                fmt = fmt.replace("%s", "%\1", 1)
        fmt = fmt.replace("%\1", "%s")
        cases += [
            f"    case {code}:",
            *(
                [f"        {control.name}({call['control']}, out);"]
                if any(n != "x" for n in used)
                else []
            ),
            f"        snprintf(buf, size, {c_string(fmt)}{''.join(', ' + a for a in args)});",
            f"        return {code};",
        ]
    n_r = max(len(inputs) + n_out, 1)
    functions = [
        "/* controllers.law.control: (tau, s, d_hat, kappa, M_s) and the "
        f"{n_weights} RBF weights */",
        "static void model_control(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        f"                          const struct {STRUCT} *p, double out[{n_out + n_weights}])",
        "{",
        f"    {control.name}({call['control']}, out);",
        "}",
        "",
        "void model_derivatives(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        f"                       const struct {STRUCT} *p, double dx[MODEL_N_STATES])",
        "{",
        "    int i;",
        "    (void)x; (void)u; (void)p;",
        "    for (i = 0; i < MODEL_N_STATES; ++i)  /* no Model Exchange: discrete states */",
        "        dx[i] = NAN;",
        "}",
        "",
        "void model_advance(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        f"                   const struct {STRUCT} *p, double step, double out[MODEL_N_STATES])",
        "{",
        f"    double all[{n_out + n_weights}];",
        "    (void)step;",
        "    model_control(x, u, p, all);",
        f"    memcpy(out, all + {n_out}, sizeof(double) * MODEL_N_STATES);",
        "}",
        "",
        "void model_outputs(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        f"                   const struct {STRUCT} *p, double out[MODEL_N_OUTPUTS])",
        "{",
        f"    double all[{n_out + n_weights}];",
        "    model_control(x, u, p, all);",
        "    memcpy(out, all, sizeof(double) * MODEL_N_OUTPUTS);",
        "}",
        "",
        "long long model_substep_count(double step)",
        "{",
        "    (void)step;",
        "    return 1;  /* no internal steps */",
        "}",
        "",
        "int model_output_problem(const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS],",
        "                         const struct ModelParameters *p, char *buf, size_t size)",
        "{",
        f"    char r[{n_r}][PYREPR_SIZE];",
        f"    double out[{n_out + n_weights}];",
        "    (void)r; (void)out;",
        f"    switch ({check.name}({call['problem']})) {{",
        "    case 0:",
        "        buf[0] = '\\0';",
        "        return 0;",
        *cases,
        "    default:",
        '        snprintf(buf, size, "no control output");',
        "        return -1;",
        "    }",
        "}",
        "",
    ]
    return NativeModel(
        table.model_identifier,
        "controllers.law",
        struct,
        parameters,
        assign,
        states,
        inputs,
        fmi,
        rules,
        definitions,
        functions,
        Rules(step=step_rules),
    )


__all__ = ["CONTROLLER_MODULES", "controller_model"]
