"""libcosim's system file of a :class:`SystemDescription`: ``OspSystemStructure.xml``."""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree as ET

from cosim.results import write_bytes

from .description import SystemDescription, fmu_variables

OSP_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"


def write_osp(desc: SystemDescription, fmu_dir: Path, folder: Path) -> Path:
    """Write ``folder/OspSystemStructure.xml`` and copy the FMUs beside it."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    root = ET.Element("OspSystemStructure", {"xmlns": OSP_NS, "version": "0.1"})
    ET.SubElement(root, "StartTime").text = repr(desc.start_time)
    ET.SubElement(root, "BaseStepSize").text = repr(desc.step)
    ET.SubElement(root, "Algorithm").text = "fixedStep"
    simulators = ET.SubElement(root, "Simulators")
    for c in desc.components:
        variables = fmu_variables(Path(fmu_dir) / c.fmu)
        sim = ET.SubElement(
            simulators, "Simulator", name=c.name, source=c.fmu, stepSize=repr(desc.step)
        )
        initial = ET.SubElement(sim, "InitialValues")
        for name, value in c.parameters.items():
            typ = variables[name][1]
            iv = ET.SubElement(initial, "InitialValue", variable=name)
            ET.SubElement(iv, typ, value=repr(value) if typ == "Real" else str(value))
        # Atomic copies with the mode of a new file (copyfile would leave a half
        # copy under the final name if interrupted).
        write_bytes(folder / c.fmu, (Path(fmu_dir) / c.fmu).read_bytes())
    connections = ET.SubElement(root, "Connections")
    for conn in desc.connections:
        vc = ET.SubElement(connections, "VariableConnection")
        ET.SubElement(vc, "Variable", simulator=conn.start[0], name=conn.start[1])
        ET.SubElement(vc, "Variable", simulator=conn.end[0], name=conn.end[1])
    ET.indent(root, space="  ")
    path = folder / "OspSystemStructure.xml"
    write_bytes(path, ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n")
    return path


__all__ = ["OSP_NS", "write_osp"]
