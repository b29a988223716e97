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
read at t_k, in the columns of :func:`cosim.master.run_columns`; the rules of
:mod:`cosim.master` end a run.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

from cosim import interrupts
from cosim.fmu import open_instance, stderr_log
from cosim.master import (PLANT_OUTPUTS, TORQUE, RunLog, RunResult, discard_reason,
                          divergence_reason, run_columns, whole_steps)

from .description import SystemDescription, SystemFileError
from .ssd import read_ssp

COUPLINGS = ("gauss-seidel", "jacobi")


class _SystemRun:
    """The instances of one run of a system, its ports and its exchange."""

    def __init__(self, desc: SystemDescription, instances: dict, coupling: str):
        self.order = [c.name for c in desc.components]
        self.instances = instances
        self.jacobi = coupling == "jacobi"
        outputs_of = {c: [] for c in self.order}
        self.inputs_of = {c: [] for c in self.order}
        for conn in desc.connections:
            outputs_of[conn.start[0]].append(conn.start[1])
            self.inputs_of[conn.end[0]].append((conn.end[1], conn.start))
        # The logged columns: the plant's states, the torque and the other outputs of
        # the component that gives the torque (the controller), each read where it is.
        controller = self._owner(TORQUE)
        extra = [v.name for v in instances[controller].model_description.modelVariables
                 if v.causality == "output" and v.name != TORQUE]
        self.names = run_columns(extra)
        self.logged = {}
        for column in self.names[1:]:
            owner = self._owner(column)
            if column not in outputs_of[owner]:
                outputs_of[owner].append(column)
            self.logged[column] = (owner, column)
        self.outputs_of = outputs_of
        self.out_ports = {c: instances[c].port(names) for c, names in outputs_of.items() if names}
        self.in_ports = {c: instances[c].port([v for v, _ in pairs])
                         for c, pairs in self.inputs_of.items() if pairs}
        self.values = {}   # (component, variable) -> value read at this t_k

    def _owner(self, name: str) -> str:
        for c in self.order:
            if any(v.name == name and v.causality == "output"
                   for v in self.instances[c].model_description.modelVariables):
                return c
        raise SystemFileError(f"no component has an output {name!r} to log")

    def _read(self, c: str) -> None:
        if c in self.out_ports:
            self.values.update(zip(((c, v) for v in self.outputs_of[c]), self.out_ports[c].get()))

    def _write(self, c: str) -> None:
        if c in self.in_ports:
            self.in_ports[c].set([self.values[src] for _, src in self.inputs_of[c]])

    def exchange(self, k: int):
        """Read all outputs and set all inputs at t_k, in the coupling's order.

        Returns what remains to be done before the components step (Jacobi
        sets the inputs after every output is read).  Jacobi starts from
        consistent initial values, as libcosim's initialization propagates
        them: the exchange at t_0 is Gauss-Seidel.
        """
        if self.jacobi and k > 0:
            for c in self.order:
                self._read(c)
            return lambda: [self._write(c) for c in self.order]
        done, written = set(), set()
        for c in self.order:
            if all(src[0] in done for _, src in self.inputs_of[c]):
                self._write(c)
                written.add(c)
            self._read(c)
            done.add(c)
        for c in self.order:
            if c not in written:
                self._write(c)
        return lambda: None

    def run(self, start: float, h: float, n: int) -> RunResult:
        log = RunLog(self.names)
        controls = [self.logged[name] for name in self.names[1 + len(PLANT_OUTPUTS):]]
        states = [self.logged[name] for name in PLANT_OUTPUTS]
        values = self.values
        for k in range(n + 1):
            t = start + k * h
            interrupts.check(t)  # Ctrl-C or SIGTERM (cosim.interrupts)
            finish_exchange = self.exchange(k)
            y = tuple(values[key] for key in states)
            reason = divergence_reason(y)
            if reason:
                return log.diverge(t, y, reason)
            u = tuple(values[key] for key in controls)
            if not all(math.isfinite(v) for v in u):
                # The controller has no torque for this state (M_s = 0, see its log).
                return log.diverge(t, y, "the controller's outputs are not finite")
            log.append((t, *y, *u))
            if k == n:
                break
            finish_exchange()
            for c in self.order:
                if not self.instances[c].do_step(t, h):
                    return log.discard(t + h, discard_reason(c, t))
        return log.result()


def run_system(desc: SystemDescription, fmu_dir: Path, coupling: str = "gauss-seidel",
               log=stderr_log) -> RunResult:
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
        raise SystemFileError(f"stop time {desc.stop_time!r} s is not a whole number of "
                              f"steps of {h!r} s")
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
