"""The master algorithm: the one loop of a plant and its controller at the communication step.

Gauss-Seidel exchange at t_k = t0 + k h (computed, never accumulated): read
the plant's outputs at t_k, compute the controller's u_k from them, set
``tau`` = u_k and ``doStep(t_k, h)``; ``tau`` is held over [t_k, t_k + h).
One row is logged per communication point k = 0..N, and a run ends by the
rules of :mod:`cosim.run_rules` (divergence, a controller without a torque, a
discarded step); a controller that handles the full circle
(:func:`controllers.handles_full_circle`) is not stopped at |theta2| > pi/2.

:func:`run_steps` is that loop, the master's core: the single-FMU run
(:func:`run_closed_loop`: the plant driver and a Python controller) and the
system master (:mod:`cosim.system.simulation`: FMUs exchanging through their
ports) hand it their exchange as four calls; it applies the rules and writes
the rows, once for both.

The controller sees the sensor's measurement of the outputs (:attr:`Scenario.sensor`,
:mod:`cosim.sensor`), never the logged true state; as the row ends with the
columns the controller logs, it ends with those the sensor logs (a sensor
model's measured angles, :data:`cosim.sensor.MEASURED_COLUMNS`).  The exact
sensor (the default) is the identity: the controller sees the outputs themselves.
"""

from __future__ import annotations

import math

from controllers import ControlDivergence

from . import interrupts
from .config import Scenario
from .registry import build_controller, columns, full_circle, value_reader
from .run_rules import (
    THETA2_LIMIT,
    RunLog,
    RunResult,
    discard_reason,
    divergence_reason,
    run_columns,
)
from .sensor import Sensor


def run_closed_loop(scenario: Scenario, plant, start_time: float = 0.0) -> RunResult:
    """Run ``scenario`` with ``plant`` (a :mod:`cosim.plant` driver, not yet initialized).

    Raises
    ------
    cosim.fmu.FmuError
        If the plant reports an FMI error (not a discard).
    """
    name = scenario.controller
    controller = build_controller(scenario)
    sensor = Sensor(scenario.sensor, scenario.step)
    # The torque and the logged columns of what step returns, as one tuple.
    step, read = sensor.feed(controller.step, value_reader(name))
    log = RunLog(run_columns((*columns(name), *(c.name for c in sensor.columns))))
    interrupts.check(start_time)
    plant.initialize(scenario.plant, scenario.initial_state, start_time)
    return run_steps(
        log,
        start_time,
        scenario.step,
        scenario.n_steps,
        full_circle(name),
        plant.outputs,
        step,
        read,
        plant.do_step,
        _the_plant,
    )


def _the_plant() -> str:
    return "the plant"


def run_steps(
    log: RunLog,
    start: float,
    h: float,
    n: int,
    full_circle: bool,
    outputs,
    step,
    read,
    advance,
    discarded_by,
) -> RunResult:
    """The master's core: the communication points t_k = ``start`` + k ``h``, k = 0..``n``.

    At each t_k: ``outputs()`` gives the plant's outputs y_k (theta1, theta2,
    omega1, omega2); the run diverges there if one is not finite or, unless
    ``full_circle``, |theta2| > pi/2.  ``read(step(y_k))`` gives the
    controller's (tau, *logged columns); a :class:`controllers.ControlDivergence`
    it raises ends the run there too.  Then the row is logged, and, before
    t_n, ``advance(t_k, h, tau)`` takes the step: False if a component
    discarded it (``discarded_by()`` names it), and the run ends with a row of
    the time t_{k+1} only.

    Parameters
    ----------
    log : RunLog
        Receives the rows (:mod:`cosim.run_rules`).

    Returns
    -------
    RunResult
    """
    interrupted = interrupts.pending
    append = log.append
    isfinite = math.isfinite
    limit = math.inf if full_circle else THETA2_LIMIT
    # The common path of one step is written for speed: every name is local,
    # the checks are inline, one row is one tuple.
    for k in range(n + 1):
        t = start + k * h
        if interrupted[0] is not None:  # Ctrl-C or SIGTERM (cosim.interrupts)
            interrupts.check(t)
        y0, y1, y2, y3 = y = outputs()
        if not (
            isfinite(y0)
            and isfinite(y1)
            and isfinite(y2)
            and isfinite(y3)
            and -limit <= y1 <= limit
        ):
            return log.diverge(t, y, divergence_reason(y))
        try:
            u = read(step(y))
        except ControlDivergence as exc:
            return log.diverge(t, y, str(exc))
        append((t, y0, y1, y2, y3, *u))
        if k == n:
            break
        if not advance(t, h, u[0]):
            return log.discard(start + (k + 1) * h, discard_reason(discarded_by(), t))
    return log.result()


__all__ = ["run_closed_loop", "run_steps"]
