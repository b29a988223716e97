"""The built-in controllers are one name-to-class table (``cosim.registry.BUILTINS``).

Oracle: the names, classes and titles as the docs and the report print them, written
out here; every place that names the built-ins (the registry's look-ups, the report's
labels, the comparison's legend, the unknown-name message) is checked against them.
"""

from __future__ import annotations

import pytest

from controllers import LqrController, SlidingModeController, SwingUpController
from cosim import registry

#: The built-ins, in the order of the tables and plots, with their classes and titles.
EXPECTED = {
    "smc-sgn": (SlidingModeController, "SMC (sgn)"),
    "smc-sat": (SlidingModeController, "SMC (sat)"),
    "smc-ann": (SlidingModeController, "SMC+ANN"),
    "lqr": (LqrController, "LQR"),
    "swingup": (SwingUpController, "swing-up"),
}


def test_every_built_in_name_maps_to_its_class_and_title():
    assert list(registry.BUILTINS) == list(EXPECTED)
    for name, (cls, title) in EXPECTED.items():
        assert registry.controller_class(name) is cls
        assert registry.canonical_name(name) == name and registry.label(name) == name
        assert registry.title(name) == title
    assert registry.SMC_NAMES == ("smc-sgn", "smc-sat", "smc-ann")


def test_the_report_and_the_comparison_read_the_titles():
    from cosim.studies.compare import _styles
    from cosim.studies.report.config import LABELS, LQR, LQR_LABEL

    assert LABELS == {n: EXPECTED[n][1] for n in ("smc-sgn", "smc-sat", "smc-ann")}
    assert (LQR, LQR_LABEL) == ("lqr", "LQR")
    styles = _styles(["smc-ann", "lqr", "examples/x.py:Mine"])
    assert [title for _, title in styles.values()] == ["SMC+ANN", "LQR", "Mine"]
    assert styles["smc-ann"][0] == "tab:red" and styles["lqr"][0] == "tab:green"


def test_an_unknown_name_lists_the_table():
    with pytest.raises(
        registry.ControllerSpecError,
        match="one of smc-sgn, smc-sat, smc-ann, lqr, swingup, or PATH.py",
    ):
        registry.canonical_name("pid")
