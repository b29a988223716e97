"""The modelDescription.xml of the native editions, written from the variable table.

The pythonfmu editions get theirs from the exporter, completed by
:mod:`~fmu_src.packaging.annotate` and :mod:`~fmu_src.packaging.complete_fmi3`;
the native editions have no exporter, so the whole description is written
here, from the same table: the same names, value references, causalities,
variabilities, units, start values (Python's ``repr``, exact) and
descriptions.  A native edition offers Co-Simulation *and* Model Exchange in
both FMI versions, and declares its C sources (FMI 2.0 ``<SourceFiles>``;
FMI 3.0 ``sources/buildDescription.xml``, :func:`build_description`).

The GUID (FMI 2.0) and the instantiation token (FMI 3.0) are stamped from the
archive's content by the build's last step.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from ..annotate import start_text

# The framework's facts (author, units, interfaces) are imported from the tree the
# build staged (fmu_src.packaging.build.use_tree), when a description is written.


def generation_tool() -> str:
    """``generationTool``: this project's generator and the project's version (``<tool> <version>``,
    as the FMI cross-check's folders need it)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return f"furuta-smc-ann-native {version('furuta-smc-ann')}"
    except PackageNotFoundError:  # a source tree that is not installed
        return "furuta-smc-ann-native 0+unknown"


#: The log categories of every edition (as pythonfmu's).
LOG_CATEGORIES = (
    "logStatusWarning",
    "logStatusDiscard",
    "logStatusError",
    "logStatusFatal",
    "logAll",
)
_CATEGORY_TEXT = {"logAll": "Log all messages."}
#: Placeholders until the content stamp (:func:`fmu_src.packaging.annotate.stamp_guid`).
UNSTAMPED = "{00000000-0000-0000-0000-000000000000}"


def _text(xml_root) -> bytes:
    ET.indent(xml_root, space="  ")
    return ET.tostring(xml_root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _category_description(name: str, version: int) -> str:
    if name in _CATEGORY_TEXT:
        return _CATEGORY_TEXT[name]
    status = name[len("logStatus") :].lower()
    return f"Log messages with fmi{version}{status.capitalize()} status."


def _root(table, version: int, date: str, capabilities, interfaces) -> ET.Element:
    from furuta_fmi import AUTHOR, LICENSE

    start, stop, step = table.default_experiment
    attrs = {"fmiVersion": f"{version}.0", "modelName": table.model_identifier}
    attrs["guid" if version == 2 else "instantiationToken"] = UNSTAMPED
    attrs.update(
        generationTool=generation_tool(),
        generationDateAndTime=date,
        variableNamingConvention="structured",
        description=table.description_for(interfaces),
        author=AUTHOR,
        license=LICENSE,
    )
    if version == 2:
        attrs["numberOfEventIndicators"] = "0"
    root = ET.Element("fmiModelDescription", attrs)
    common = {"modelIdentifier": table.model_identifier, **capabilities}
    return root, common, (start, stop, step)


def _units(root, table, version, interfaces):
    from furuta_fmi.units import UNIT_DEFINITIONS

    units = sorted({v.unit for v in table.edition(version, interfaces) if v.unit})
    defs = ET.SubElement(root, "UnitDefinitions")
    for unit in units:
        el = ET.SubElement(defs, "Unit", name=unit)
        ET.SubElement(el, "BaseUnit", {k: str(e) for k, e in UNIT_DEFINITIONS[unit].items()})


def _log_and_experiment(root, version, experiment):
    cats = ET.SubElement(root, "LogCategories")
    for name in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=_category_description(name, version))
    start, stop, step = experiment
    ET.SubElement(
        root,
        "DefaultExperiment",
        startTime=repr(float(start)),
        stopTime=repr(float(stop)),
        stepSize=repr(float(step)),
    )


def _calculated_output(v) -> bool:
    """An output computed in initialization mode (FMI lists it as an initial unknown)."""
    return v.causality == "output" and v.initial in ("calculated", "approx")


def fmi2_model_description(table, date: str, sources, interfaces=None) -> bytes:
    """FMI 2.0 modelDescription.xml of ``table``'s native edition offering ``interfaces``
    (default: CS + ME)."""
    from furuta_fmi.variables import CO_SIMULATION, INTERFACES, MODEL_EXCHANGE

    interfaces = INTERFACES if interfaces is None else tuple(interfaces)
    caps = {"canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true"}
    root, common, experiment = _root(table, 2, date, caps, interfaces)
    for interface, extra in (
        ("ModelExchange", {"completedIntegratorStepNotNeeded": "true"}),
        ("CoSimulation", {"canHandleVariableCommunicationStepSize": "true"}),
    ):
        if {"ModelExchange": MODEL_EXCHANGE, "CoSimulation": CO_SIMULATION}[
            interface
        ] not in interfaces:
            continue
        el = ET.SubElement(root, interface, {**common, **extra})
        files = ET.SubElement(el, "SourceFiles")
        for name in sources:
            ET.SubElement(files, "File", name=name)
    _units(root, table, 2, interfaces)
    _log_and_experiment(root, 2, experiment)
    variables = table.edition(2, interfaces)
    index = {v.name: i + 1 for i, v in enumerate(variables)}  # FMI 2.0 indices are 1-based
    mv = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(variables):
        attrs = {
            "name": v.name,
            "valueReference": str(vr),
            "description": v.documented_description,
            "causality": v.causality,
            "variability": v.variability,
        }
        if v.initial is not None:
            attrs["initial"] = v.initial
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        real = {}
        if v.start is not None:
            real["start"] = start_text(v.start)
        if v.derivative_of is not None:
            real["derivative"] = str(index[v.derivative_of])
        if v.unit:
            real["unit"] = v.unit
        ET.SubElement(sv, v.type, real)
    ms = ET.SubElement(root, "ModelStructure")
    direct = table.direct_dependencies(2, interfaces)
    outputs = ET.SubElement(ms, "Outputs")
    for v in variables:
        if v.causality == "output":
            ET.SubElement(
                outputs,
                "Unknown",
                index=str(index[v.name]),
                dependencies=" ".join(str(index[d]) for d in direct[v.name]),
            )
    if any(v.derivative_of is not None for v in variables):  # FMI 2.0: never empty
        derivatives = ET.SubElement(ms, "Derivatives")
        for v in variables:
            if v.derivative_of is not None:
                ET.SubElement(
                    derivatives,
                    "Unknown",
                    index=str(index[v.name]),
                    dependencies=" ".join(str(index[d]) for d in direct[v.name]),
                )
    initial = ET.SubElement(ms, "InitialUnknowns")
    set_by = table.initial_dependencies()
    for v in variables:
        if v.name in set_by:
            ET.SubElement(
                initial,
                "Unknown",
                index=str(index[v.name]),
                dependencies=" ".join(str(index[d]) for d in set_by[v.name]),
            )
        elif v.derivative_of is not None or _calculated_output(v):
            ET.SubElement(initial, "Unknown", index=str(index[v.name]))  # on every known
    return _text(root)


def fmi3_model_description(table, date: str, interfaces=None) -> bytes:
    """FMI 3.0 modelDescription.xml of ``table``'s native edition offering ``interfaces``
    (default: CS + ME)."""
    from furuta_fmi.variables import CO_SIMULATION, INTERFACES, MODEL_EXCHANGE

    interfaces = INTERFACES if interfaces is None else tuple(interfaces)
    caps = {"canGetAndSetFMUState": "true", "canSerializeFMUState": "true"}
    root, common, experiment = _root(table, 3, date, caps, interfaces)
    if MODEL_EXCHANGE in interfaces:
        ET.SubElement(root, "ModelExchange", {**common, "needsCompletedIntegratorStep": "false"})
    if CO_SIMULATION in interfaces:
        ET.SubElement(
            root, "CoSimulation", {**common, "canHandleVariableCommunicationStepSize": "true"}
        )
    _units(root, table, 3, interfaces)
    _log_and_experiment(root, 3, experiment)
    variables = table.edition(3, interfaces)
    vr = {v.name: i for i, v in enumerate(variables)}
    mv = ET.SubElement(root, "ModelVariables")
    for v in variables:
        attrs = {
            "name": v.name,
            "valueReference": str(vr[v.name]),
            "description": v.documented_description,
            "causality": v.causality,
            "variability": v.variability,
        }
        if v.initial is not None:
            attrs["initial"] = v.initial
        if v.derivative_of is not None:
            attrs["derivative"] = str(vr[v.derivative_of])
        if v.start is not None:
            attrs["start"] = start_text(v.start)
        if v.unit:
            attrs["unit"] = v.unit
        ET.SubElement(mv, v.fmi3_type, attrs)
    ms = ET.SubElement(root, "ModelStructure")
    direct = table.direct_dependencies(3, interfaces)
    for kind, chosen in (
        ("Output", lambda v: v.causality == "output"),
        ("ContinuousStateDerivative", lambda v: v.derivative_of is not None),
    ):
        for v in variables:
            if chosen(v):
                ET.SubElement(
                    ms,
                    kind,
                    valueReference=str(vr[v.name]),
                    dependencies=" ".join(str(vr[d]) for d in direct[v.name]),
                )
    set_by = table.initial_dependencies()
    for v in variables:
        if v.name in set_by:
            ET.SubElement(
                ms,
                "InitialUnknown",
                valueReference=str(vr[v.name]),
                dependencies=" ".join(str(vr[d]) for d in set_by[v.name]),
            )
        elif v.derivative_of is not None or _calculated_output(v):
            ET.SubElement(ms, "InitialUnknown", valueReference=str(vr[v.name]))
    return _text(root)


def build_description(table, sources, language: str = "C99") -> bytes:
    """FMI 3.0 ``sources/buildDescription.xml``: how an importer compiles ``sources``."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=table.model_identifier)
    files = ET.SubElement(config, "SourceFileSet", language=language)
    for name in sources:
        ET.SubElement(files, "SourceFile", name=name)
    return _text(root)


__all__ = [
    "build_description",
    "generation_tool",
    "fmi2_model_description",
    "fmi3_model_description",
]
