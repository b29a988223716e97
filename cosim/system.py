"""The closed loop as a system of FMUs: one description, SSP and OSP files, a master.

:func:`closed_loop_system` describes the plant FMU and the controller FMU,
their five connections, the parameter values of a :class:`Scenario` and the
experiment.  From that one description:

* :func:`write_ssp` writes an SSP 1.0 archive (``SystemStructure.ssd`` with
  inline parameter values, the two FMUs under ``resources/``); the values of
  all components form one named parameter set (one ``ssv:ParameterSet`` of
  that name per component), because a tool such as ecos applies the set the
  user names and ignores the others;
* :func:`write_osp` writes ``OspSystemStructure.xml`` (libcosim's format)
  with the FMUs beside it;
* :func:`read_ssp` reads such an archive back, and :func:`run_system` runs it
  with the project's fixed-step master.

Coupling of :func:`run_system`
------------------------------
``gauss-seidel`` (default)
    at t_k, component by component in system order (plant, controller):
    set its inputs from the outputs already exchanged at t_k, read its
    outputs; then every component does ``doStep(t_k, h)``.  The controller
    sees x_k and the plant applies u_k over [t_k, t_k + h): the Python
    master's loop exactly.
``jacobi``
    at t_k (k > 0) every component's outputs are read first (with the inputs
    of the previous exchange), then all inputs are set, then every component
    steps; the exchange at t_0 is Gauss-Seidel (consistent initial values).
    The plant then applies, over [t_k, t_k + h), the controller output of
    t_{k-1} (u_0 twice, then u_1, u_2, ...): a delay of one step.  This is
    what the fixed-step algorithms of libcosim and of ecos do (see the README).

In both, the logged ``tau`` is the torque the plant applies over [t_k, t_k + h).

Both log, per t_k, the plant's outputs and the controller's outputs read at
t_k (columns of :data:`cosim.loop.COLUMNS`).
"""

from __future__ import annotations

import math
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

from controllers import Variant, gain_names
from furuta_model import UNCERTAIN_PARAMETERS, parameter_info, parameter_names

from .config import Scenario
from .fmu import FmuError, FmuInstance, stderr_log
from .loop import COLUMNS, RunResult, divergence_reason
from .plant import OUTPUT_NAMES, _start_values

SYSTEM_NAME = "FurutaClosedLoop"
PLANT_FMU = "FurutaPendulum.fmu"
CONTROLLER_FMU = "SmcAnnController.fmu"
COUPLINGS = ("gauss-seidel", "jacobi")
#: Name of the parameter set of an SSP file when the caller names none.
DEFAULT_PARAMETER_SET = "scenario"

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
OSP_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


class SystemFileError(ValueError):
    """A system file is invalid or does not describe a runnable system."""


@dataclass(frozen=True)
class Component:
    """One FMU instance of the system."""

    name: str
    fmu: str            #: file name of the FMU
    parameters: dict    #: start values of parameters, by variable name


@dataclass(frozen=True)
class Connection:
    """Output ``start`` = (component, variable) feeds input ``end``."""

    start: tuple
    end: tuple


@dataclass(frozen=True)
class SystemDescription:
    """Components, connections and experiment of a co-simulation."""

    name: str
    components: tuple
    connections: tuple
    start_time: float
    stop_time: float
    step: float

    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        raise SystemFileError(f"system {self.name} has no component {name!r}")


def _finite_values(values: dict) -> dict:
    """``values`` without the non-finite ones, which are left to the FMU's start value.

    The one parameter that may be non-finite is tau_max, whose default inf (no
    torque limit) is the FMU's start; libcosim reads neither ``inf`` nor XML
    Schema's ``INF`` in an SSP, so the files leave it out and the FMU keeps its
    start.  A non-finite value other than a parameter's default cannot be said so.

    Raises
    ------
    SystemFileError
        For a non-finite value that is not the parameter's default.
    """
    out = {}
    for name, value in values.items():
        if math.isfinite(value):
            out[name] = value
        elif name not in parameter_names() or parameter_info(name)["default"] != value:
            raise SystemFileError(f"a system file cannot set {name} = {value!r}: only its "
                                  f"default may be non-finite")
    return out


def closed_loop_system(scenario: Scenario) -> SystemDescription:
    """The plant + controller system of ``scenario`` (its parameters, 0 to t_end).

    Raises
    ------
    SystemFileError
        If the scenario's controller is not an SMC variant: the controller FMU
        implements those only.
    """
    if not isinstance(scenario.controller, Variant):
        raise SystemFileError(f"the controller FMU implements the SMC variants only, not "
                              f"{scenario.controller_name}")
    model = scenario.controller_model()
    plant = Component("plant", PLANT_FMU, _finite_values(
        _start_values(scenario.plant, scenario.initial_state)))
    controller = Component("controller", CONTROLLER_FMU, {
        "variant": scenario.controller.code,
        **{n: getattr(scenario.gains, n) for n in gain_names()},
        "theta1_ref": scenario.theta1_ref,
        "sample_period": scenario.step,
        **{f"{n}_hat": getattr(model, n) for n in (*UNCERTAIN_PARAMETERS, "g")},
    })
    connections = (*(Connection(("plant", n), ("controller", n)) for n in OUTPUT_NAMES),
                   Connection(("controller", "tau"), ("plant", "tau")))
    return SystemDescription(SYSTEM_NAME, (plant, controller), connections,
                             0.0, scenario.t_end, scenario.step)


# -- variables of the FMUs (for connector kinds and units) ----------------------

def _fmu_variables(fmu: Path) -> dict:
    """name -> (causality, type, unit) from an FMU's modelDescription."""
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = {}
    for var in root.iter("ScalarVariable"):
        typ = next(iter(var))
        out[var.get("name")] = (var.get("causality"), typ.tag, typ.get("unit"))
    return out


def _units(fmu_dir: Path, desc: SystemDescription) -> dict:
    """Unit definitions (name -> BaseUnit attributes) used by the FMUs."""
    units = {}
    for c in desc.components:
        with zipfile.ZipFile(fmu_dir / c.fmu) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        for unit in root.iter("Unit"):
            units[unit.get("name")] = dict(unit.find("BaseUnit").attrib)
    return units


# -- SSP -------------------------------------------------------------------------

def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _ssd(desc: SystemDescription, fmu_dir: Path, parameter_set: str) -> bytes:
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": desc.name})
    system = ET.SubElement(root, _q("ssd", "System"), name=desc.name)
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    for c in desc.components:
        variables = _fmu_variables(fmu_dir / c.fmu)
        comp = ET.SubElement(elements, _q("ssd", "Component"), {
            "name": c.name, "type": "application/x-fmu-sharedlibrary",
            "source": f"resources/{c.fmu}"})
        connectors = ET.SubElement(comp, _q("ssd", "Connectors"))
        connected = {v for conn in desc.connections for (e, v) in (conn.start, conn.end)
                     if e == c.name}
        for name, (causality, typ, unit) in variables.items():
            if name in connected or name in c.parameters:
                kind = causality if causality in ("input", "output") else "parameter"
                connector = ET.SubElement(connectors, _q("ssd", "Connector"),
                                          name=name, kind=kind)
                ET.SubElement(connector, _q("ssc", typ), {"unit": unit} if unit else {})
        bindings = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
        values = ET.SubElement(ET.SubElement(bindings, _q("ssd", "ParameterBinding")),
                               _q("ssd", "ParameterValues"))
        # One name for every component's set: SSP tools group the sets by
        # name, and ecos applies only the one named by --parameterSet.
        pset = ET.SubElement(values, _q("ssv", "ParameterSet"),
                             version="1.0", name=parameter_set)
        params = ET.SubElement(pset, _q("ssv", "Parameters"))
        for name, value in c.parameters.items():
            typ = variables[name][1]
            p = ET.SubElement(params, _q("ssv", "Parameter"), name=name)
            ET.SubElement(p, _q("ssv", typ), value=repr(value) if typ == "Real" else str(value))
    conns = ET.SubElement(system, _q("ssd", "Connections"))
    for conn in desc.connections:
        ET.SubElement(conns, _q("ssd", "Connection"), {
            "startElement": conn.start[0], "startConnector": conn.start[1],
            "endElement": conn.end[0], "endConnector": conn.end[1]})
    units = ET.SubElement(root, _q("ssd", "Units"))
    for name, exponents in sorted(_units(fmu_dir, desc).items()):
        unit = ET.SubElement(units, _q("ssc", "Unit"), name=name)
        ET.SubElement(unit, _q("ssc", "BaseUnit"), exponents)
    ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                  startTime=repr(desc.start_time), stopTime=repr(desc.stop_time))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def write_ssp(desc: SystemDescription, fmu_dir: Path, path: Path,
              parameter_set: str = DEFAULT_PARAMETER_SET) -> Path:
    """Write the SSP archive of ``desc`` (FMUs taken from ``fmu_dir``), atomically.

    The components' parameter values form the parameter set ``parameter_set``
    (``ecos simulate --parameterSet NAME`` applies it).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ssd = _ssd(desc, Path(fmu_dir), parameter_set)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", ssd)
            for c in desc.components:
                z.write(Path(fmu_dir) / c.fmu, f"resources/{c.fmu}")
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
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
        raise SystemFileError(f"{path} is not an SSP archive with a SystemStructure.ssd: "
                           f"{exc}") from exc
    system = root.find("ssd:System", NS)
    if system is None:
        raise SystemFileError(f"{path}: SystemStructure.ssd has no System")
    components, names = [], {}
    for comp in system.iterfind("ssd:Elements/ssd:Component", NS):
        source = comp.get("source", "")
        if not (Path(dest) / source).is_file():
            raise SystemFileError(f"{path}: component {comp.get('name')!r} source {source!r} "
                                  f"is not in the archive")
        variables = names[comp.get("name")] = _fmu_variables(Path(dest) / source)
        params = {}
        for p in comp.iterfind(".//ssv:Parameter", NS):
            name, value = p.get("name"), next(iter(p), None)
            if name not in variables or value is None:
                raise SystemFileError(f"{path}: component {comp.get('name')!r} has no "
                                      f"variable {name!r}, or its value is missing")
            params[name] = _parse(path, f"{comp.get('name')}.{name}", value.get("value"),
                                  value.tag.split("}")[1])
        components.append(Component(comp.get("name"), Path(source).name, params))
    connections = []
    for c in system.iterfind("ssd:Connections/ssd:Connection", NS):
        conn = Connection((c.get("startElement"), c.get("startConnector")),
                          (c.get("endElement"), c.get("endConnector")))
        for element, connector in (conn.start, conn.end):
            if connector not in names.get(element, {}):
                raise SystemFileError(f"{path}: a connection names {element}.{connector}, "
                                      f"which no component has")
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
    if not (math.isfinite(step) and step > 0 and math.isfinite(start) and math.isfinite(stop)
            and stop > start):
        raise SystemFileError(f"{path}: needs finite times, stopTime > startTime and "
                              f"sample_period > 0 (got {start!r}, {stop!r}, {step!r})")
    return SystemDescription(root.get("name", path.stem), tuple(components), tuple(connections),
                             start, stop, step)


def _parse(path: Path, what: str, text, typ: str):
    """``text`` as the number of FMI type ``typ``, or SystemFileError naming ``what``."""
    try:
        return _number(text, typ)
    except (TypeError, ValueError):
        raise SystemFileError(f"{path}: {what} = {text!r} is not a valid {typ}") from None


# -- OSP (libcosim) ----------------------------------------------------------------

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
        variables = _fmu_variables(Path(fmu_dir) / c.fmu)
        sim = ET.SubElement(simulators, "Simulator", name=c.name, source=c.fmu,
                            stepSize=repr(desc.step))
        initial = ET.SubElement(sim, "InitialValues")
        for name, value in c.parameters.items():
            typ = variables[name][1]
            iv = ET.SubElement(initial, "InitialValue", variable=name)
            ET.SubElement(iv, typ, value=repr(value) if typ == "Real" else str(value))
        shutil.copyfile(Path(fmu_dir) / c.fmu, folder / c.fmu)
    connections = ET.SubElement(root, "Connections")
    for conn in desc.connections:
        vc = ET.SubElement(connections, "VariableConnection")
        ET.SubElement(vc, "Variable", simulator=conn.start[0], name=conn.start[1])
        ET.SubElement(vc, "Variable", simulator=conn.end[0], name=conn.end[1])
    ET.indent(root, space="  ")
    path = folder / "OspSystemStructure.xml"
    path.write_bytes(ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n")
    return path


# -- the master ------------------------------------------------------------------

def run_system(desc: SystemDescription, fmu_dir: Path, coupling: str = "gauss-seidel",
               log=stderr_log) -> RunResult:
    """Run ``desc`` with FMUs from ``fmu_dir`` at its step; log :data:`COLUMNS`.

    Raises
    ------
    SystemFileError
        On an unknown coupling or a system this master cannot log.
    cosim.fmu.FmuError
        If an FMU fails or refuses a call.
    """
    if coupling not in COUPLINGS:
        raise SystemFileError(f"unknown coupling {coupling!r}; known: {', '.join(COUPLINGS)}")
    h = desc.step
    ratio = (desc.stop_time - desc.start_time) / h
    n = round(ratio)
    if abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise SystemFileError(f"stop time {desc.stop_time!r} s is not a whole number of "
                           f"steps of {h!r} s")
    instances = {}
    try:
        for c in desc.components:
            instances[c.name] = FmuInstance(Path(fmu_dir) / c.fmu, c.name, log)
        outputs_of = {c.name: [] for c in desc.components}
        inputs_of = {c.name: [] for c in desc.components}
        for conn in desc.connections:
            outputs_of[conn.start[0]].append(conn.start[1])
            inputs_of[conn.end[0]].append((conn.end[1], conn.start))
        logged = {}
        for column in COLUMNS[1:]:
            owner = next((c for c in desc.components
                          if _is_output(instances[c.name], column)), None)
            if owner is None:
                raise SystemFileError(f"no component has an output {column!r} to log")
            if column not in outputs_of[owner.name]:
                outputs_of[owner.name].append(column)
            logged[column] = owner.name
        out_ports = {c: instances[c].port(names) for c, names in outputs_of.items() if names}
        in_ports = {c: instances[c].port([v for v, _ in pairs])
                    for c, pairs in inputs_of.items() if pairs}
        for c in desc.components:
            instances[c.name].initialize(c.parameters, desc.start_time)
        return _master_loop(desc, n, coupling, instances, outputs_of, inputs_of, out_ports,
                            in_ports, logged)
    finally:
        for inst in instances.values():
            inst.close()


def _is_output(instance: FmuInstance, name: str) -> bool:
    return any(v.name == name and v.causality == "output"
               for v in instance.model_description.modelVariables)


def _master_loop(desc, n, coupling, instances, outputs_of, inputs_of, out_ports, in_ports,
                 logged) -> RunResult:
    h = desc.step
    order = [c.name for c in desc.components]
    values = {}                      # (component, variable) -> value read at this t_k

    def read(c):
        if c in out_ports:
            values.update(zip(((c, v) for v in outputs_of[c]), out_ports[c].get()))

    def write(c):
        if c in in_ports:
            in_ports[c].set([values[src] for _, src in inputs_of[c]])

    def exchange(k):
        """Read all outputs and set all inputs at t_k, in the coupling's order.

        Jacobi starts from consistent initial values, as libcosim's
        initialization propagates them: the exchange at t_0 is Gauss-Seidel.
        """
        if coupling == "jacobi" and k > 0:
            for c in order:
                read(c)
            return lambda: [write(c) for c in order]
        done, written = set(), set()
        for c in order:
            if all(src[0] in done for _, src in inputs_of[c]):
                write(c)
                written.add(c)
            read(c)
            done.add(c)
        for c in order:
            if c not in written:
                write(c)
        return lambda: None

    rows = []
    nan = math.nan
    diverged_at = None   # reason: set by each row's check of the outputs
    for k in range(n + 1):
        t = desc.start_time + k * h
        finish_exchange = exchange(k)
        y = tuple(values[(logged[name], name)] for name in COLUMNS[1:5])
        reason = divergence_reason(y)
        if reason:
            rows.append((t, *y, nan, nan, nan, nan))
            diverged_at = t
            break
        u = tuple(values[(logged[name], name)] for name in COLUMNS[5:])
        if not all(math.isfinite(v) for v in u):
            # The controller has no torque for this state (M_s = 0, see its log).
            rows.append((t, *y, nan, nan, nan, nan))
            diverged_at, reason = t, "the controller's outputs are not finite"
            break
        rows.append((t, *y, *u))
        if k == n:
            break
        finish_exchange()
        for c in order:
            if not instances[c].do_step(t, h):
                diverged_at, reason = t + h, f"{c} discarded the step from t = {t:.10g} s"
                break
        if diverged_at is not None:
            rows.append((diverged_at, *(nan,) * 8))
            break
    return RunResult(rows, diverged_at, reason)


def build_system_files(scenario: Scenario, fmu_dir: Path, dest: Path,
                       parameter_set: str = DEFAULT_PARAMETER_SET) -> tuple[Path, Path]:
    """Write ``dest/FurutaClosedLoop.ssp`` and ``dest/FurutaClosedLoop/OspSystemStructure.xml``.

    ``parameter_set`` names the SSP file's parameter set (the scenario's name).
    """
    desc = closed_loop_system(scenario)
    ssp = write_ssp(desc, fmu_dir, Path(dest) / f"{SYSTEM_NAME}.ssp", parameter_set)
    osp = write_osp(desc, fmu_dir, Path(dest) / SYSTEM_NAME)
    return ssp, osp


def run_ssp(path: Path, coupling: str = "gauss-seidel", log=stderr_log) -> RunResult:
    """Read the SSP archive ``path`` into a temporary folder and run it."""
    with tempfile.TemporaryDirectory(prefix="cosim-ssp-") as tmp:
        desc = read_ssp(path, Path(tmp))
        return run_system(desc, Path(tmp) / "resources", coupling, log)


__all__ = ["Component", "Connection", "SystemDescription", "SystemFileError", "COUPLINGS",
           "DEFAULT_PARAMETER_SET",
           "closed_loop_system", "write_ssp", "read_ssp", "write_osp", "run_system",
           "run_ssp", "build_system_files", "FmuError"]


def main(argv=None) -> int:
    """``python -m cosim.system [--dest build]``: the system files of the demo scenario."""
    import argparse
    import sys

    from .config import make_scenario

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--dest", type=Path, default=Path("build"),
                        help="folder with the two FMUs; the system files go there too")
    parser.add_argument("--preset", default="demo",
                        help="scenario of the parameter values; also the name of the SSP "
                             "file's parameter set")
    args = parser.parse_args(argv)
    try:
        for path in build_system_files(make_scenario(args.preset), args.dest, args.dest,
                                       parameter_set=args.preset):
            print(path)
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
