"""The master algorithm: the closed loop of the plant and a Python controller at the communication step.

Gauss-Seidel exchange at t_k = t0 + k h (computed, never accumulated): read
the plant's outputs at t_k, compute the controller's u_k from them, set
``tau`` = u_k and ``doStep(t_k, h)``; ``tau`` is held over [t_k, t_k + h).
One row is logged per communication point k = 0..N, and a run ends by the
rules of :mod:`cosim.master` (divergence, a controller without a torque, a
discarded step); a controller that handles the full circle
(:func:`controllers.handles_full_circle`) is not stopped at |theta2| > pi/2.

With a sensor model (:attr:`Scenario.sensor`, :mod:`cosim.sensor`) the
controller sees the measurement of the outputs, never the logged true state,
and each row ends with the measured angles (:data:`cosim.sensor.MEASURED_COLUMNS`).
Without one (the default) the controller sees the outputs themselves.
"""

from __future__ import annotations

import math

from controllers import ControlDivergence

from . import interrupts
from .config import Scenario
from .master import (THETA2_LIMIT, RunLog, RunResult, discard_reason,
                     divergence_reason, run_columns)
from .registry import build_controller, columns, full_circle, value_reader
from .sensor import MEASURED_COLUMNS, Sensor


def run_closed_loop(scenario: Scenario, plant, start_time: float = 0.0) -> RunResult:
    """Run ``scenario`` with ``plant`` (a :mod:`cosim.plant` driver, not yet initialized).

    Raises
    ------
    cosim.fmu.FmuError
        If the plant reports an FMI error (not a discard).
    """
    if not scenario.sensor.is_exact:
        return _run_with_sensor(scenario, plant, start_time)
    controller = build_controller(scenario)
    logged = columns(scenario.controller)
    log = RunLog(run_columns(logged))
    # The torque and the logged columns of what step returns, as one tuple.
    values = value_reader(scenario.controller)
    interrupted = interrupts.pending
    interrupts.check(start_time)
    plant.initialize(scenario.plant, scenario.initial_state, start_time)
    h = scenario.step
    n = scenario.n_steps
    append = log.append
    outputs = plant.outputs
    step = controller.step
    do_step = plant.do_step
    isfinite = math.isfinite
    limit = math.inf if full_circle(scenario.controller) else THETA2_LIMIT
    # The common path of one step is written for speed: every name is local,
    # the checks are inline, one row is one tuple.
    for k in range(n + 1):
        t = start_time + k * h
        if interrupted[0] is not None:  # Ctrl-C or SIGTERM (cosim.interrupts)
            interrupts.check(t)
        y0, y1, y2, y3 = y = outputs()
        if not (isfinite(y0) and isfinite(y1) and isfinite(y2) and isfinite(y3)
                and -limit <= y1 <= limit):
            return log.diverge(t, y, divergence_reason(y))
        try:
            u = values(step(y))
        except ControlDivergence as exc:
            return log.diverge(t, y, str(exc))
        append((t, y0, y1, y2, y3, *u))
        if k == n:
            break
        if not do_step(t, h, u[0]):
            return log.discard(start_time + (k + 1) * h, discard_reason("the plant", t))
    return log.result()


def _run_with_sensor(scenario: Scenario, plant, start_time: float) -> RunResult:
    """:func:`run_closed_loop` with the controller seeing the sensor's measurement."""
    controller = build_controller(scenario)
    log = RunLog((*run_columns(columns(scenario.controller)), *MEASURED_COLUMNS))
    values = value_reader(scenario.controller)
    sensor = Sensor(scenario.sensor, scenario.step)
    interrupts.check(start_time)
    plant.initialize(scenario.plant, scenario.initial_state, start_time)
    h, n = scenario.step, scenario.n_steps
    limit = math.inf if full_circle(scenario.controller) else THETA2_LIMIT
    for k in range(n + 1):
        t = start_time + k * h
        interrupts.check(t)
        y = plant.outputs()
        if not (all(math.isfinite(v) for v in y) and abs(y[1]) <= limit):
            return log.diverge(t, y, divergence_reason(y))
        measured = sensor.measure(y)
        try:
            u = values(controller.step(measured))
        except ControlDivergence as exc:
            return log.diverge(t, y, str(exc))
        log.append((t, *y, *u, measured[0], measured[1]))
        if k == n:
            break
        if not plant.do_step(t, h, u[0]):
            return log.discard(start_time + (k + 1) * h, discard_reason("the plant", t))
    return log.result()


__all__ = ["run_closed_loop"]
