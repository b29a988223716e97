"""The project's fixed-step master for a system of FMUs (:class:`SystemDescription`).

Coupling
--------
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
    what the fixed-step algorithms of libcosim and of ecos do.

In both, the logged ``tau`` is the torque the plant applies over [t_k, t_k + h).
Each row holds, per t_k, the plant's outputs and the controller's outputs
read at t_k, in the columns of :func:`cosim.run_rules.run_columns`.  The
exchange is handed to the master's one loop (:func:`cosim.loop.run_steps`),
which applies the rules of :mod:`cosim.run_rules` and ends a run.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

from furuta_model import whole_steps

from controllers import ControlDivergence
from cosim import interrupts
from cosim.fmu import open_instance, stderr_log
from cosim.loop import run_steps
from cosim.run_rules import PLANT_OUTPUTS, TORQUE, RunLog, RunResult, run_columns

from .description import SystemDescription, SystemFileError
from .ssd import read_ssp

COUPLINGS = ("gauss-seidel", "jacobi")


class _SystemRun:
    """The instances of one run of a system, its ports and its exchange.

    The hot path calls the FMUs' own C functions (``fmi2GetReal``/``fmi2SetReal``,
    ``fmi3GetFloat64``/``fmi3SetFloat64``, ``doStep``: :meth:`cosim.fmu.common.RealPort.raw`)
    on ctypes arrays made once, as partial functions of their fixed arguments: no
    Python frame between the loop and the FMU.  Each component's outputs go into
    one array, the logged ones first in the order of the columns; an input array
    whose sources are consecutive outputs of one component *is* that part of its
    output array (``from_buffer``: nothing is copied, the FMU reads what the other
    wrote), else its values are copied in before it is set.
    """

    def __init__(self, desc: SystemDescription, instances: dict, coupling: str):
        self.order = [c.name for c in desc.components]
        self.instances = instances
        self.jacobi = coupling == "jacobi"
        self.inputs_of = {c: [] for c in self.order}
        connected = {c: [] for c in self.order}
        for conn in desc.connections:
            connected[conn.start[0]].append(conn.start[1])
            self.inputs_of[conn.end[0]].append((conn.end[1], conn.start))
        # The logged columns: the plant's states, the torque and the other outputs of
        # the component that gives the torque (the controller), each read where it is.
        controller = self._owner(TORQUE)
        extra = [
            v.name
            for v in instances[controller].model_description.modelVariables
            if v.causality == "output" and v.name != TORQUE
        ]
        self.names = run_columns(extra)
        owners = [self._owner(column) for column in self.names[1:]]
        outputs_of = {
            c: [col for col, o in zip(self.names[1:], owners) if o == c] for c in self.order
        }
        for c in self.order:
            outputs_of[c] += [v for v in dict.fromkeys(connected[c]) if v not in outputs_of[c]]
        self.outputs_of = outputs_of
        self.out_ports = {c: instances[c].port(names) for c, names in outputs_of.items() if names}
        position = {(c, v): i for c, names in outputs_of.items() for i, v in enumerate(names)}
        self.in_ports, self._copies = {}, {}
        for c, pairs in self.inputs_of.items():
            if not pairs:
                continue
            sources = [src for _, src in pairs]
            first = sources[0]
            at = position[first]
            consecutive = all(
                src[0] == first[0] and position[src] == at + i for i, src in enumerate(sources)
            )
            shared = self.out_ports[first[0]].values_at(at, len(sources)) if consecutive else None
            self.in_ports[c] = instances[c].port([v for v, _ in pairs], values=shared)
            if shared is None:
                self._copies[c] = [
                    (i, self.out_ports[src[0]].values, position[src])
                    for i, src in enumerate(sources)
                ]
        # The rows: the time, the plant's states (one run of its output array), then the
        # other columns as runs of consecutive outputs of one array.
        self._segments = []
        for k, (column, owner) in enumerate(zip(self.names[1:], owners)):
            i = position[(owner, column)]
            last = self._segments[-1] if self._segments else None
            if last and k != len(PLANT_OUTPUTS) and last[0] == owner and last[2] == i:
                last[2] = i + 1
            else:
                self._segments.append([owner, i, i + 1])

    def _owner(self, name: str) -> str:
        for c in self.order:
            if any(
                v.name == name and v.causality == "output"
                for v in self.instances[c].model_description.modelVariables
            ):
                return c
        raise SystemFileError(f"no component has an output {name!r} to log")

    def _calls(self, k: int) -> tuple[list, list]:
        """The exchange at t_k as two lists of ``(call, instance, what)``: the C calls
        (and the copies of the inputs that share no array) before the row is logged,
        and those after it, in the coupling's order.

        Gauss-Seidel: component by component in system order, its inputs set when
        their sources are read, then its outputs read; the inputs left, after; all
        before the row.  Jacobi (k > 0): every output read before the row, every
        input set after it.  Jacobi starts from consistent initial values, as
        libcosim's initialization propagates them: the exchange at t_0 is Gauss-Seidel.
        """

        def read(c):
            return [self.out_ports[c].raw_get()] if c in self.out_ports else []

        def write(c):
            if c not in self.in_ports:
                return []
            calls = [self._copier(c)] if c in self._copies else []
            return calls + [self.in_ports[c].raw_set()]

        if self.jacobi and k > 0:
            return (
                [x for c in self.order for x in read(c)],
                [x for c in self.order for x in write(c)],
            )
        calls, done, written = [], set(), set()
        for c in self.order:
            if all(src[0] in done for _, src in self.inputs_of[c]):
                calls += write(c)
                written.add(c)
            calls += read(c)
            done.add(c)
        return calls + [x for c in self.order if c not in written for x in write(c)], []

    def _copier(self, c: str):
        """A call that copies the values of ``c``'s inputs into its own array (status 0)."""
        target = self.in_ports[c].values
        copies = self._copies[c]

        def copy():
            for i, source, j in copies:
                target[i] = source[j]
            return 0

        return copy, self.instances[c], "copy"

    def run(self, start: float, h: float, n: int) -> RunResult:
        """The exchange as the four calls of the master's one loop
        (:func:`cosim.loop.run_steps`)."""
        arrays = {c: port.values for c, port in self.out_ports.items()}
        (states, s0, s1), *controls = [(arrays[c], i, j) for c, i, j in self._segments]
        steps = [self.instances[c].raw_do_step(h) for c in self.order]
        refusing = [inst for inst in self.instances.values() if inst.refuses_by_log]
        first, later = self._calls(0), self._calls(1)
        exchange, after = first, first[1]
        isfinite = math.isfinite
        discarded_by = [""]

        def outputs():
            nonlocal exchange, after
            before, after = exchange
            exchange = later
            for call, inst, what in before:
                status = call()
                if status > 1:
                    inst.check(what, status)
            for inst in refusing:  # a refusal logged at error, status OK
                inst.check("the exchange", 0)
            return states[s0:s1]

        def finite(u):
            # A finite sum has finite terms; a sum that overflowed is looked at term by term.
            if not isfinite(sum(u)) and not all(isfinite(v) for v in u):
                # The controller has no torque for this state (M_s = 0, see its log).
                raise ControlDivergence("the controller's outputs are not finite")
            return u

        # The controller's columns: one run of its output array (the closed loop's
        # case), else a list of runs joined at each step; the values read as a tuple.
        if len(controls) == 1:
            ((values, c0, c1),) = controls

            def control(y):
                u = values[c0:c1]
                if not isfinite(sum(u)):
                    finite(u)
                return u
        else:

            def control(y):
                u = []
                for part, i, j in controls:
                    u += part[i:j]
                return finite(u)

        def advance(t, h, tau):
            for call, inst, what in after:
                status = call()
                if status > 1:
                    inst.check(what, status)
            for do_step, step_start, inst in steps:
                step_start.value = t
                inst.last_status = ""
                status = do_step()
                if status and not inst.step_done(status):
                    discarded_by[0] = inst.name
                    return False
            return True

        # No controller FMU handles the full circle: the system is the balancing loop.
        return run_steps(
            RunLog(self.names),
            start,
            h,
            n,
            False,
            outputs,
            control,
            tuple,
            advance,
            lambda: discarded_by[0],
        )


def run_system(
    desc: SystemDescription, fmu_dir: Path, coupling: str = "gauss-seidel", log=stderr_log
) -> RunResult:
    """Run ``desc`` with FMUs from ``fmu_dir`` at its step.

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
    n = whole_steps(desc.stop_time - desc.start_time, h)
    if n is None:
        raise SystemFileError(
            f"stop time {desc.stop_time!r} s is not a whole number of steps of {h!r} s"
        )
    instances = {}
    try:
        with interrupts.held():
            for c in desc.components:
                interrupts.check(desc.start_time)
                instances[c.name] = open_instance(Path(fmu_dir) / c.fmu, c.name, log)
            system = _SystemRun(desc, instances, coupling)
            for c in desc.components:
                interrupts.check(desc.start_time)
                instances[c.name].initialize(c.parameters, desc.start_time)
            return system.run(desc.start_time, h, n)
    finally:
        for inst in instances.values():
            inst.close()


def run_ssp(path: Path, coupling: str = "gauss-seidel", log=stderr_log) -> RunResult:
    """Read the SSP archive ``path`` into a temporary folder and run it."""
    with tempfile.TemporaryDirectory(prefix="cosim-ssp-") as tmp:
        desc = read_ssp(path, Path(tmp))
        return run_system(desc, Path(tmp) / "resources", coupling, log)


__all__ = ["COUPLINGS", "run_ssp", "run_system"]
