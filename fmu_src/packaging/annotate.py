"""Build step: complete the modelDescription.xml that pythonfmu writes.

pythonfmu 0.7 writes no units, no unit definitions, no output dependencies
and a new GUID on every build.  :func:`annotate_model_description` completes
the modelDescription of a built FMU so that FMI tools can trust it (the build,
:mod:`fmu_src.packaging.build`, fills in its arguments from the model's
variable table):

* ``<UnitDefinitions>`` with the SI base-unit exponents of every unit used,
  and a ``unit`` on every Real variable;
* ``dependencies`` on every output (the inputs it depends on *directly*, at
  the same instant; empty for a plant whose outputs are its states), and the
  ``<InitialUnknowns>`` that FMI 2.0 requires for outputs whose ``initial``
  is ``approx`` or ``calculated`` (with the dependencies given, or none,
  i.e. depending on everything, which is always correct);
* a GUID derived from the FMU's content (:func:`stamp_guid`, the build's
  last step), so the same sources give the same GUID and any change gives
  another one.

Standard library only.
"""

from __future__ import annotations

import hashlib
import math
import uuid
from xml.etree import ElementTree as ET

from .archive import MODEL_DESCRIPTION

# Fixed namespace of this project's content GUIDs (uuid5 needs one).
_GUID_NAMESPACE = uuid.UUID("0f4c1e2a-8d3b-5a7e-9c61-2b7f0e5d4a10")
# Element order of fmiModelDescription in the FMI 2.0 schema.
_ORDER = (
    "ModelExchange",
    "CoSimulation",
    "UnitDefinitions",
    "TypeDefinitions",
    "LogCategories",
    "DefaultExperiment",
    "VendorAnnotations",
    "ModelVariables",
    "ModelStructure",
)


class AnnotationError(ValueError):
    """The modelDescription cannot be completed (a variable lacks a unit, ...)."""


def _initial_of_output(var: ET.Element) -> str:
    """``initial`` of an output ScalarVariable; where it is not written, FMI 2.0's
    default (exact for a constant, calculated otherwise: pythonfmu omits it unless
    the slave declares it)."""
    default = "exact" if var.get("variability") == "constant" else "calculated"
    return var.get("initial", default)


def annotate_model_description(
    xml: bytes,
    units: dict[str, str],
    unit_definitions: dict[str, dict[str, int]],
    direct_dependencies: dict[str, list[str]],
    guid: str | None = None,
    initial_dependencies: dict[str, list[str]] | None = None,
) -> bytes:
    """Return ``xml`` with unit definitions, units, output dependencies and ``guid``.

    Parameters
    ----------
    xml : bytes
        modelDescription.xml as written by pythonfmu.
    units : dict
        Unit name of every Real variable, by variable name.
    unit_definitions : dict
        For each unit name, its SI base-unit exponents, e.g. ``{"kg": 1, "m": 2}``.
    direct_dependencies : dict
        For each output, the names of the inputs it depends on directly.
    guid : str, optional
        New GUID; the one in ``xml`` is kept when None.
    initial_dependencies : dict, optional
        For outputs in ``<InitialUnknowns>``, the variables their initial
        value depends on; an output not given depends on everything.
    """
    root = ET.fromstring(xml)
    if guid is not None:
        root.set("guid", guid)
    variables = root.find("ModelVariables")
    index = {}
    used = set()
    for i, var in enumerate(variables.findall("ScalarVariable"), start=1):
        name = var.get("name")
        index[name] = i
        real = var.find("Real")
        if real is None:
            continue
        if name not in units:
            raise AnnotationError(f"no unit given for the Real variable {name!r}")
        unit = units[name]
        if unit not in unit_definitions:
            raise AnnotationError(f"unit {unit!r} of {name!r} has no definition")
        real.set("unit", unit)
        used.add(unit)

    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    unit_defs = ET.Element("UnitDefinitions")
    for unit in sorted(used):
        u = ET.SubElement(unit_defs, "Unit", name=unit)
        ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in unit_definitions[unit].items()})
    root.append(unit_defs)

    outputs = root.find("ModelStructure/Outputs")
    names_by_index = {i: n for n, i in index.items()}
    for unknown in outputs if outputs is not None else []:
        name = names_by_index[int(unknown.get("index"))]
        if name not in direct_dependencies:
            raise AnnotationError(f"no direct dependencies given for the output {name!r}")
        deps = direct_dependencies[name]
        missing = [d for d in deps if d not in index]
        if missing:
            raise AnnotationError(f"output {name!r} depends on unknown variables {missing}")
        unknown.set("dependencies", " ".join(str(index[d]) for d in deps))
        if deps:
            unknown.set("dependenciesKind", " ".join("dependent" for _ in deps))

    structure = root.find("ModelStructure")
    for old in structure.findall("InitialUnknowns"):
        structure.remove(old)
    calculated = [
        var
        for var in variables.findall("ScalarVariable")
        if var.get("causality") == "output" and _initial_of_output(var) in ("approx", "calculated")
    ]
    if calculated:
        initial = ET.Element("InitialUnknowns")
        for var in calculated:
            unknown = ET.SubElement(initial, "Unknown", index=str(index[var.get("name")]))
            deps = (initial_dependencies or {}).get(var.get("name"))
            if deps is not None:
                unknown.set("dependencies", " ".join(str(index[d]) for d in deps))
        # Schema order: Outputs, Derivatives, InitialUnknowns.
        structure.append(initial)

    children = sorted(root, key=lambda e: _ORDER.index(e.tag) if e.tag in _ORDER else 99)
    for child in list(root):
        root.remove(child)
    root.extend(children)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def start_text(value) -> str:
    """``value`` as a ``start`` attribute: Python's repr of a float, the shortest text
    that reads back as the same double (pythonfmu writes ``%.16g``, which does not:
    0.057499999999999996 becomes 0.0575), ``str`` of an int; the non-finite doubles in
    the spelling of xs:double (``INF``, ``-INF``, ``NaN``; Python's ``inf`` is not one,
    and ``tau_max``'s default, no torque limit, is infinite)."""
    if isinstance(value, float):
        if math.isinf(value):
            return "INF" if value > 0 else "-INF"
        return "NaN" if math.isnan(value) else repr(value)
    return str(int(value))


def exact_start_values(xml: bytes, starts: dict[str, float | int]) -> bytes:
    """``xml`` (FMI 2.0 or 3.0) with every ``start`` rewritten from ``starts`` (by name).

    Raises
    ------
    AnnotationError
        If a variable has a ``start`` and no value in ``starts`` or the other way
        round: the modelDescription and the table disagree.
    """
    root = ET.fromstring(xml)
    fmi2 = root.get("fmiVersion") == "2.0"
    for var in root.find("ModelVariables"):
        name = var.get("name")
        # FMI 2.0: <ScalarVariable name=...><Real start=.../>; FMI 3.0: <Float64 name=... start=...>
        holder = next(iter(var), None) if fmi2 else var
        has_start = holder is not None and "start" in holder.attrib
        if has_start != (name in starts):
            raise AnnotationError(
                f"variable {name!r}: the modelDescription "
                f"{'has' if has_start else 'has no'} start value, the "
                f"table {'has none' if has_start else 'has one'}"
            )
        if has_start:
            holder.set("start", start_text(starts[name]))
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def content_guid(members: dict[str, bytes]) -> str:
    """A GUID derived from every member of an FMU except the GUID-bearing lines.

    The modelDescription enters without its ``guid`` and
    ``generationDateAndTime`` attributes, so a rebuild of unchanged sources
    gives the same GUID.
    """
    return content_uuid(members, _GUID_NAMESPACE, ("guid", "generationDateAndTime"))


def content_uuid(members: dict[str, bytes], namespace: uuid.UUID, volatile) -> str:
    """``{uuid5}`` of every member of an FMU, the modelDescription without the
    root attributes ``volatile`` (those a rebuild of the same sources changes)."""
    digest = hashlib.sha256()
    for name in sorted(members):
        data = members[name]
        if name == MODEL_DESCRIPTION:
            root = ET.fromstring(data)
            for attribute in volatile:
                root.attrib.pop(attribute, None)
            data = ET.tostring(root)
        digest.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    return "{" + str(uuid.uuid5(namespace, digest.hexdigest())) + "}"


def set_root_attribute(xml: bytes, name: str, value: str) -> bytes:
    """``xml`` with the root element's attribute ``name`` set to ``value``."""
    root = ET.fromstring(xml)
    root.set(name, value)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def stamp_guid(members: dict[str, bytes]) -> dict[str, bytes]:
    """The FMI 2.0 archive with its GUID set to :func:`content_guid` (the build's last step)."""
    return {
        **members,
        MODEL_DESCRIPTION: set_root_attribute(
            members[MODEL_DESCRIPTION], "guid", content_guid(members)
        ),
    }
