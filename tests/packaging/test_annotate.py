"""The build's completion of pythonfmu's modelDescription (``fmu_src.packaging.annotate``).

Oracle: the FMI 2.0 standard's rules for ``<InitialUnknowns>``: every output
whose ``initial`` is approx or calculated, written or by default (calculated for
an output that is not constant, exact for a constant one).
"""

from __future__ import annotations

import math
from xml.etree import ElementTree as ET

import pytest

from fmu_src.packaging.annotate import annotate_model_description

_XML = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{{0}}">
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous">
      <Real start="0.0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output"
                    variability="{variability}"{initial}><Real{start}/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="2"/></Outputs></ModelStructure>
</fmiModelDescription>
"""


@pytest.mark.parametrize(
    "variability, initial, listed",
    [
        ("continuous", None, True),  # FMI 2.0 default: calculated
        ("continuous", "calculated", True),
        ("continuous", "approx", True),
        ("continuous", "exact", False),
        ("constant", None, False),  # default of a constant: exact
    ],
)
def test_initial_unknowns_are_the_outputs_calculated_or_approx(variability, initial, listed):
    xml = _XML.format(
        variability=variability,
        initial="" if initial is None else f' initial="{initial}"',
        start=' start="1.0"' if initial in ("exact", "approx") or variability == "constant" else "",
    )
    out = ET.fromstring(
        annotate_model_description(xml.encode(), {"u": "1", "y": "1"}, {"1": {}}, {"y": ["u"]})
    )
    unknowns = out.findall("ModelStructure/InitialUnknowns/Unknown")
    assert [u.get("index") for u in unknowns] == (["2"] if listed else [])


@pytest.mark.parametrize(
    "value, text",
    [
        (math.inf, "INF"),
        (-math.inf, "-INF"),
        (math.nan, "NaN"),
        (0.01, "0.01"),
        (0.057499999999999996, "0.057499999999999996"),
        (1e300, "1e+300"),
        (3, "3"),
    ],
)
def test_start_values_are_written_in_xs_double_spelling(value, text):
    """XML Schema's xs:double spells infinity INF (fmpy's validation refuses Python's
    'inf', the default of tau_max); finite values are Python's exact repr."""
    from fmu_src.packaging.annotate import start_text

    assert start_text(value) == text
    assert float(text) == value or math.isnan(value)
