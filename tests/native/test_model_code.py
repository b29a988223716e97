"""The refusal rules of a generated native model (``fmu_src.packaging.native.model_code``).

Oracle: the Python rule itself.  A rule's message is asked of the Python at values
that break it, and the generator must refuse what it cannot write in C as the
Python says it: a rule the Python does not refuse, a Python that checks in
another order than the C would, a probe value the message writes twice.  A
change of a message in the model's Python changes the generated C.
"""

from __future__ import annotations

import math

import pytest

from fmu_src.packaging.native.generate import generate
from fmu_src.packaging.native.refusal_rules import (
    Rule,
    Rules,
    probe_format,
    probe_rules,
    rule_functions,
)
from fmu_src.packaging.native.translate import TranslationError

C_NAMES = {"h": "step", "t": "current_time", "own": "own_time"}
BASE = {"h": 0.01, "t": 0.0, "own": 0.0}


def toy(v) -> str:
    """A model's step rule: the step size, then the time."""
    if not v["h"] > 0.0:
        return f"step {v['h']!r} must be > 0 (100% sure)"
    if v["t"] != v["own"]:
        return f"time {v['t']!r} s is not the FMU's {v['own']!r} s"
    return ""


def _rules():
    return [
        Rule("!(step > 0.0)", {"h": -1.5}),
        Rule("current_time != own_time", {"t": 1.25, "own": 0.375}),
    ]


def test_each_message_is_the_pythons_with_the_probe_values_as_arguments():
    size, time = probe_rules(toy, BASE, _rules(), C_NAMES, "toy")
    assert (size.format, size.args) == ("step %s must be > 0 (100%% sure)", ["step"])
    assert (time.format, time.args) == (
        "time %s s is not the FMU's %s s",
        ["current_time", "own_time"],
    )
    # the C: the rules in order, each message with Python's repr of its values
    c = "\n".join(rule_functions(Rules(step=[size, time])))
    assert c.index('"step %s must be > 0 (100%% sure)", pyrepr(step, r[0])') < c.index(
        '"time %s s is not the FMU\'s %s s", pyrepr(current_time, r[0]), pyrepr(own_time, r[1])'
    )


def test_a_python_that_checks_in_another_order_is_refused():
    with pytest.raises(TranslationError, match="does not refuse"):
        probe_rules(toy, BASE, _rules()[::-1], C_NAMES, "toy")


def test_a_rule_the_python_does_not_refuse_is_refused():
    with pytest.raises(TranslationError, match="the Python accepts"):
        probe_rules(toy, BASE, [Rule("!isfinite(step)", {"h": math.inf})], C_NAMES, "toy")


def test_base_values_the_python_refuses_are_refused():
    with pytest.raises(TranslationError, match="refuses the base values"):
        probe_rules(toy, {**BASE, "h": 0.0}, _rules(), C_NAMES, "toy")


def test_a_probe_value_written_twice_is_refused():
    with pytest.raises(TranslationError, match="2 times"):
        probe_format("t = 0.5 s, again 0.5 s", {"t": 0.5}, C_NAMES)


def test_a_changed_message_of_the_python_changes_the_generated_c(monkeypatch):
    from furuta_fmus.FurutaPendulum import model

    before = generate("FurutaPendulum")["model.c"]
    assert "(steps must be contiguous)" in before
    monkeypatch.setattr(
        model,
        "time_problem",
        lambda current, own: (
            "" if current == own else f"doStep at {current!r} s, but the FMU is at {own!r} s"
        ),
    )
    after = generate("FurutaPendulum")["model.c"]
    assert "(steps must be contiguous)" not in after
    assert (
        '"doStep at %s s, but the FMU is at %s s", pyrepr(current_time, r[0]), '
        "pyrepr(own_time, r[1])" in after
    )
