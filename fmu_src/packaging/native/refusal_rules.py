"""The refusals of a generated native model, with the Python's messages: a
:class:`Rule` is a C condition and the message the model's Python gives when it
holds (asked of the Python by :func:`probe_rules`, never retyped), and
:func:`rule_functions` writes model.h's ``model_*_problem`` functions of them.

May import the standard library and :mod:`.translate` (the C literals);
:mod:`.model_code` writes these functions into ``model.c``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .translate import TranslationError, c_string


@dataclass
class Rule:
    """One refusal of a model's Python, as C: the ``condition`` (a C expression) under which
    the model refuses, and the message the Python gives then.

    ``probe`` are values (by name) that break the rule; :func:`probe_rules` asks the
    Python at them, and writes each probe value its message shows as a %s of its C
    expression (:func:`probe_format`): the message is the Python's, never retyped.
    """

    condition: str
    probe: dict
    format: str = ""  #: printf format (filled by probe_rules)
    args: list = field(default_factory=list)  #: its C arguments, doubles


def probe_format(message: str, probe: dict, c_names: dict) -> tuple[str, list]:
    """``message`` as a printf format: each probe value written in it (as Python's repr)
    a %s of its C expression ``c_names[name]``; (format, the C expressions in order)."""
    found = []
    for name, value in probe.items():
        text = repr(value)
        count = message.count(text)
        if count > 1:
            raise TranslationError(
                f"the message {message!r} writes the probe value {text} "
                f"{count} times: choose another probe for {name}"
            )
        if count == 1:
            found.append((message.index(text), text, name))
    found.sort()
    fmt, at = "", 0
    for start, text, _name in found:
        if start < at:
            raise TranslationError(f"the probe values of {message!r} overlap: choose others")
        fmt += message[at:start].replace("%", "%%") + "%s"
        at = start + len(text)
    return fmt + message[at:].replace("%", "%%"), [c_names[name] for _, _, name in found]


def probe_rules(answer, base: dict, rules: list, c_names: dict, what: str) -> list:
    """``rules`` with their messages from the Python's ``answer(values) -> str`` (the
    refusal at those values, "" if none), checked in the Python's order.

    ``base`` are values the Python accepts; each rule's probe, put over them, must be
    refused, and where two rules' probes break both, the Python must name the one
    listed first (the C checks them in list order).
    """

    def ask(values):
        return answer({**base, **values})

    if ask({}):
        raise TranslationError(f"{what}: the Python refuses the base values {base}: {ask({})}")
    for rule in rules:
        message = ask(rule.probe)
        if not message:
            raise TranslationError(
                f"{what}: the Python accepts {rule.probe}, which the C refuses ({rule.condition})"
            )
        rule.format, rule.args = probe_format(message, rule.probe, c_names)
    for i, first in enumerate(rules):
        for later in rules[i + 1 :]:
            if set(first.probe) & set(later.probe):
                continue
            if ask({**later.probe, **first.probe}) != ask(first.probe):
                raise TranslationError(
                    f"{what}: the Python does not refuse {first.probe} "
                    f"before {later.probe}, as the C would"
                )
    return rules


def time_rule() -> Rule:
    """:func:`furuta_fmi.lifecycle.time_problem`: the step must start at the FMU's time."""
    return Rule(
        "!model_same_time(current_time, own_time)", {"current_time": 1.25, "own_time": 0.375}
    )


# lifecycle.time_problem's test, abs(a - b) <= tolerance * max(1.0, abs(own)).
SAME_TIME = """\
static int model_same_time(double current_time, double own_time)
{
    double scale = fabs(own_time) > 1.0 ? fabs(own_time) : 1.0;   /* max(1.0, abs(own)) */
    return fabs(current_time - own_time) <= MODEL_TIME_RELATIVE_TOLERANCE * scale;
}
"""

# furuta_model.Range.admits over MODEL_PARAMETERS' ranges (model.h), with the
# finiteness message first where inf is no valid value (PendulumParameters.__post_init__).
PARAMETER_CHECK = """\
    for (i = 0; i < MODEL_N_PARAMETERS; ++i) {
        const ModelParameter *p = &MODEL_PARAMETERS[i];
        const ParameterRange *range = &p->range;
        double v = values[i];
        int admitted;
        if (p->integer)
            snprintf(r[0], sizeof r[0], "%lld", (long long)v);
        else
            pyrepr(v, r[0]);
        if (range->finite_message != NULL && !isfinite(v)) {
            snprintf(buf, size, range->finite_message, r[0]);
            return;
        }
        if (isnan(v) || (isinf(v) && !range->allow_inf))
            admitted = 0;
        else
            admitted = (range->inclusive ? v >= range->minimum : v > range->minimum)
                       && v <= range->maximum && !(range->nonzero && v == 0.0);
        if (!admitted) {
            snprintf(buf, size, range->range_message, r[0]);
            return;
        }
    }
"""


@dataclass
class Rules:
    """A model's refusals (model.h's model_*_problem), each a list of :class:`Rule`."""

    initial: list = field(default_factory=list)  #: of the initial values, after the parameters
    step: list = field(default_factory=list)  #: of doStep
    derivatives: list = field(default_factory=list)  #: of the derivatives (Model Exchange)
    discard: list = field(default_factory=list)  #: of a step's new state x (discarded)


#: model.h's rule functions: (name, parameters, what Rules holds for it).
RULE_FUNCTIONS = (
    (
        "model_setup_problem",
        "const double values[MODEL_N_PARAMETERS], const double initial[MODEL_N_STATES]",
        "initial",
    ),
    (
        "model_step_problem",
        "double current_time, double step, double own_time, "
        "const double values[MODEL_N_PARAMETERS], const double u[MODEL_N_INPUTS]",
        "step",
    ),
    ("model_derivative_problem", "const double u[MODEL_N_INPUTS]", "derivatives"),
    (
        "model_discard_problem",
        "double current_time, const double x[MODEL_N_STATES], const double u[MODEL_N_INPUTS]",
        "discard",
    ),
)


def rule_functions(rules: Rules) -> list:
    """The C of model.h's rule functions: each rule in order, its message the Python's."""
    lines = [SAME_TIME]
    for name, params, part in RULE_FUNCTIONS:
        listed = getattr(rules, part)
        n = max([len(rule.args) for rule in listed] + [1])
        lines += [
            f"void {name}({params}, char *buf, size_t size)",
            "{",
            f"    char r[{n}][PYREPR_SIZE];",
        ]
        if part == "initial":
            lines.append("    int i;")
        unused = [p.split()[-1].split("[")[0] for p in params.split(", ")]
        lines += [
            "    (void)r; (void)size; " + " ".join(f"(void){u};" for u in unused),
            "    buf[0] = '\\0';",
        ]
        if part == "initial":
            lines.append(PARAMETER_CHECK.rstrip("\n"))
        for rule in listed:
            args = "".join(f", pyrepr({a}, r[{k}])" for k, a in enumerate(rule.args))
            lines += [
                f"    if ({rule.condition}) {{",
                f"        snprintf(buf, size, {c_string(rule.format)}{args});",
                "        return;",
                "    }",
            ]
        lines += ["}", ""]
    return lines
