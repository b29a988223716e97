"""SSP 1.0 system files of a :class:`SystemDescription`: write and read ``.ssp`` archives.

:func:`write_ssp` writes an SSP archive (``SystemStructure.ssd`` with inline
parameter values, the FMUs under ``resources/``); the values of all
components form one named parameter set (one ``ssv:ParameterSet`` of that
name per component), because a tool such as ecos applies the set the user
names and ignores the others.  :func:`read_ssp` reads such an archive back.
The connectors' kinds, types and units are the FMUs' own (their
modelDescription, read by fmpy).
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from cosim.results import write_zip

from .description import (
    Component,
    Connection,
    SystemDescription,
    SystemFileError,
    fmu_variables,
    unit_definitions,
)

#: Name of the parameter set of an SSP file when the caller names none.
DEFAULT_PARAMETER_SET = "scenario"

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


def _units(fmu_dir: Path, desc: SystemDescription) -> dict:
    """Unit definitions (name -> BaseUnit attributes) used by the FMUs."""
    units = {}
    for c in desc.components:
        units.update(unit_definitions(Path(fmu_dir) / c.fmu))
    return units


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _ssd(desc: SystemDescription, fmu_dir: Path, parameter_set: str) -> bytes:
    root = ET.Element(
        _q("ssd", "SystemStructureDescription"), {"version": "1.0", "name": desc.name}
    )
    system = ET.SubElement(root, _q("ssd", "System"), name=desc.name)
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    for c in desc.components:
        variables = fmu_variables(fmu_dir / c.fmu)
        comp = ET.SubElement(
            elements,
            _q("ssd", "Component"),
            {
                "name": c.name,
                "type": "application/x-fmu-sharedlibrary",
                "source": f"resources/{c.fmu}",
            },
        )
        connectors = ET.SubElement(comp, _q("ssd", "Connectors"))
        connected = {
            v for conn in desc.connections for (e, v) in (conn.start, conn.end) if e == c.name
        }
        for name, (causality, typ, unit) in variables.items():
            if name in connected or name in c.parameters:
                kind = causality if causality in ("input", "output") else "parameter"
                connector = ET.SubElement(connectors, _q("ssd", "Connector"), name=name, kind=kind)
                ET.SubElement(connector, _q("ssc", typ), {"unit": unit} if unit else {})
        bindings = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
        values = ET.SubElement(
            ET.SubElement(bindings, _q("ssd", "ParameterBinding")), _q("ssd", "ParameterValues")
        )
        # One name for every component's set: SSP tools group the sets by
        # name, and ecos applies only the one named by --parameterSet.
        pset = ET.SubElement(values, _q("ssv", "ParameterSet"), version="1.0", name=parameter_set)
        params = ET.SubElement(pset, _q("ssv", "Parameters"))
        for name, value in c.parameters.items():
            typ = variables[name][1]
            p = ET.SubElement(params, _q("ssv", "Parameter"), name=name)
            ET.SubElement(p, _q("ssv", typ), value=repr(value) if typ == "Real" else str(value))
    conns = ET.SubElement(system, _q("ssd", "Connections"))
    for conn in desc.connections:
        ET.SubElement(
            conns,
            _q("ssd", "Connection"),
            {
                "startElement": conn.start[0],
                "startConnector": conn.start[1],
                "endElement": conn.end[0],
                "endConnector": conn.end[1],
            },
        )
    units = ET.SubElement(root, _q("ssd", "Units"))
    for name, exponents in sorted(_units(fmu_dir, desc).items()):
        unit = ET.SubElement(units, _q("ssc", "Unit"), name=name)
        ET.SubElement(unit, _q("ssc", "BaseUnit"), exponents)
    ET.SubElement(
        root,
        _q("ssd", "DefaultExperiment"),
        startTime=repr(desc.start_time),
        stopTime=repr(desc.stop_time),
    )
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def write_ssp(
    desc: SystemDescription, fmu_dir: Path, path: Path, parameter_set: str = DEFAULT_PARAMETER_SET
) -> Path:
    """Write the SSP archive of ``desc`` (FMUs taken from ``fmu_dir``), atomically.

    The components' parameter values form the parameter set ``parameter_set``
    (``ecos simulate --parameterSet NAME`` applies it).
    """
    ssd = _ssd(desc, Path(fmu_dir), parameter_set)
    members = [("SystemStructure.ssd", ssd)]
    members += [
        (f"resources/{c.fmu}", (Path(fmu_dir) / c.fmu).read_bytes()) for c in desc.components
    ]
    path = write_zip(members, path)
    return path


def _number(text: str, typ: str):
    return int(text) if typ in ("Integer", "Boolean") else float(text)


def read_ssp(path: Path, dest: Path) -> SystemDescription:
    """Read an SSP archive written by :func:`write_ssp`; extract its FMUs into ``dest``.

    Raises
    ------
    SystemFileError
        If the archive or its SystemStructure.ssd is missing or malformed.
    """
    path = Path(path)
    if not path.is_file():
        raise SystemFileError(f"system file not found: {path}")
    try:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("SystemStructure.ssd"))
            z.extractall(dest)
    except (zipfile.BadZipFile, KeyError, ET.ParseError) as exc:
        raise SystemFileError(
            f"{path} is not an SSP archive with a SystemStructure.ssd: {exc}"
        ) from exc
    system = root.find("ssd:System", NS)
    if system is None:
        raise SystemFileError(f"{path}: SystemStructure.ssd has no System")
    components, names = [], {}
    for comp in system.iterfind("ssd:Elements/ssd:Component", NS):
        source = comp.get("source", "")
        if not (Path(dest) / source).is_file():
            raise SystemFileError(
                f"{path}: component {comp.get('name')!r} source {source!r} is not in the archive"
            )
        variables = names[comp.get("name")] = fmu_variables(Path(dest) / source)
        params = {}
        for p in comp.iterfind(".//ssv:Parameter", NS):
            name, value = p.get("name"), next(iter(p), None)
            if name not in variables or value is None:
                raise SystemFileError(
                    f"{path}: component {comp.get('name')!r} has no "
                    f"variable {name!r}, or its value is missing"
                )
            params[name] = _parse(
                path, f"{comp.get('name')}.{name}", value.get("value"), value.tag.split("}")[1]
            )
        components.append(Component(comp.get("name"), Path(source).name, params))
    connections = []
    for c in system.iterfind("ssd:Connections/ssd:Connection", NS):
        conn = Connection(
            (c.get("startElement"), c.get("startConnector")),
            (c.get("endElement"), c.get("endConnector")),
        )
        for element, connector in (conn.start, conn.end):
            if connector not in names.get(element, {}):
                raise SystemFileError(
                    f"{path}: a connection names {element}.{connector}, which no component has"
                )
        connections.append(conn)
    experiment = root.find("ssd:DefaultExperiment", NS)
    if experiment is None or experiment.get("stopTime") is None:
        raise SystemFileError(f"{path}: no DefaultExperiment stopTime")
    controller = next((c for c in components if "sample_period" in c.parameters), None)
    if controller is None:
        raise SystemFileError(f"{path}: no component has a sample_period (the step)")
    start = _parse(path, "startTime", experiment.get("startTime", "0"), "Real")
    stop = _parse(path, "stopTime", experiment.get("stopTime"), "Real")
    step = float(controller.parameters["sample_period"])
    if not (
        math.isfinite(step)
        and step > 0
        and math.isfinite(start)
        and math.isfinite(stop)
        and stop > start
    ):
        raise SystemFileError(
            f"{path}: needs finite times, stopTime > startTime and "
            f"sample_period > 0 (got {start!r}, {stop!r}, {step!r})"
        )
    return SystemDescription(
        root.get("name", path.stem), tuple(components), tuple(connections), start, stop, step
    )


def _parse(path: Path, what: str, text, typ: str):
    """``text`` as the number of FMI type ``typ``, or SystemFileError naming ``what``."""
    try:
        return _number(text, typ)
    except (TypeError, ValueError):
        raise SystemFileError(f"{path}: {what} = {text!r} is not a valid {typ}") from None


__all__ = ["DEFAULT_PARAMETER_SET", "NS", "read_ssp", "write_ssp"]
