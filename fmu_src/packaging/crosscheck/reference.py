"""The experiment of the cross-check bundle and its reference solution, computed without the FMU.

The experiment
--------------
The FMU's default start values (paper parameters, theta2(0) = 0.4 rad): an
importer of the cross-check runs the FMU with its defaults, so the reference
must start there.  The input is a torque staircase (:data:`TORQUE_STEPS`):
piecewise constant, with jumps only at communication points, written with a
repeated time stamp at each jump (Appendix B's example).  Between jumps every
interpolation rule gives the same value, and the FMU holds ``tau`` over each
communication step anyway (zero-order hold, ``canInterpolateInputs="false"``),
so any importer whose communication grid contains the jump times feeds the FMU
exactly the staircase.  A smooth signal would not be well defined: the torque
the FMU sees would depend on the importer's step and its sampling.

The reference is computed independently of the FMU: ``scipy.integrate.solve_ivp``
(DOP853, rtol :data:`REFERENCE_RTOL`, atol :data:`REFERENCE_ATOL`) on
:func:`furuta_model.dynamics`, the one copy of the equations of motion,
integrated over each communication step [t_k, t_k + h] with the torque held.
The FMU integrates the same equations with classic RK4 at 200 Hz, so the two
differ by RK4's truncation error only.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from furuta_fmus.FurutaPendulum import TABLE
from furuta_model import (
    ParameterError,
    PendulumParameters,
    PendulumState,
    applied_torque,
    dynamics,
    parameter_names,
    same_time,
)

#: Experiment of the bundle [s]: the FMU's default experiment (the paper's run at
#: the master's 100 Hz).
START_TIME, STOP_TIME, STEP_SIZE = TABLE.default_experiment

#: Input staircase: (time [s] from which the torque holds, torque tau [N.m]).
#: Free fall for 1 s, then alternating pushes of the base of at most 0.01 N.m.
#: Measured: theta1 in [-0.33, 2.78] rad, theta2 from 0.4 rad through hanging
#: (pi) to 5.68 rad (0.6 rad short of upright on the other side) and back,
#: |omega1| <= 20.3 rad/s, |omega2| <= 15.4 rad/s: smooth, no full turn.
TORQUE_STEPS: tuple[tuple[float, float], ...] = (
    (0.0, 0.0),
    (1.0, 0.01),
    (3.0, -0.01),
    (5.0, 0.005),
    (7.0, -0.005),
    (9.0, 0.0),
)

#: solve_ivp tolerances of the reference.  DOP853 at these tolerances is about
#: 1e-9 off the exact solution, far below the 1e-4 relative error of the FMU's
#: 200 Hz RK4 that the comparison has to resolve.
REFERENCE_RTOL = 1e-10
REFERENCE_ATOL = 1e-12

# Times in the CSV files are multiples of StepSize.  Written with 12
# significant digits, the binary noise of k * h (about 1e-16 s) disappears
# and a microsecond stays resolved up to 1e6 s.
_TIME_DIGITS = 12

#: The FMU's states, its outputs (the states and the applied torque) and its
#: inputs, from its variable table.
STATE_NAMES = tuple(TABLE.initial_values)
OUTPUT_NAMES = TABLE.outputs
INPUT_NAMES = TABLE.inputs
_INITIAL_VALUES = tuple(TABLE.initial_values[n] for n in STATE_NAMES)
#: The output of the torque that acts (the input, limited to +-tau_max).
(_APPLIED,) = (n for n in OUTPUT_NAMES if n not in STATE_NAMES)


class BundleError(RuntimeError):
    """The bundle cannot be made: missing or unusable FMU, unwritable folder."""


# -- the experiment -----------------------------------------------------------


def step_count(start: float = START_TIME, stop: float = STOP_TIME, step: float = STEP_SIZE) -> int:
    """Number N of communication steps of size ``step`` [s] from ``start`` to ``stop``."""
    if not (step > 0.0 and math.isfinite(step) and stop > start):
        raise BundleError(
            f"need StepSize > 0 and StopTime > StartTime, got {start!r}, {stop!r}, {step!r}"
        )
    n = round((stop - start) / step)
    # k h computed in floating point is a few ulp off, a real mismatch a fraction of a step
    if not same_time(n * step, stop - start):
        raise BundleError(
            f"StopTime - StartTime = {stop - start!r} s is not a whole "
            f"number of steps of {step!r} s"
        )
    return n


def grid_index(t: float, start: float = START_TIME, step: float = STEP_SIZE) -> int:
    """The k with t = start + k step [s], or BundleError if ``t`` is off the grid."""
    k = round((t - start) / step)
    if not same_time(start + k * step, t):
        raise BundleError(
            f"torque jump at t = {t!r} s is not a communication point "
            f"(multiple of {step!r} s from {start!r} s)"
        )
    return k


def held_torques(
    steps=TORQUE_STEPS, start: float = START_TIME, stop: float = STOP_TIME, step: float = STEP_SIZE
) -> np.ndarray:
    """Torque tau_k [N.m] held over each communication step [t_k, t_k + h), k = 0..N-1."""
    n = step_count(start, stop, step)
    if not steps or grid_index(steps[0][0], start, step) != 0:
        raise BundleError(f"the torque staircase must start at StartTime = {start!r} s")
    taus = np.empty(n)
    bounds = [grid_index(t, start, step) for t, _ in steps] + [n]
    if any(b1 <= b0 for b0, b1 in zip(bounds, bounds[1:])):
        raise BundleError("torque jumps must be increasing and before StopTime")
    for (_, tau), k0, k1 in zip(steps, bounds, bounds[1:]):
        if not math.isfinite(tau):
            raise BundleError(f"torque {tau!r} is not finite")
        taus[k0:k1] = tau
    return taus


def _file_time(t: float) -> float:
    return float(f"{t:.{_TIME_DIGITS}g}")


def input_table(
    steps=TORQUE_STEPS, start: float = START_TIME, stop: float = STOP_TIME, step: float = STEP_SIZE
) -> pd.DataFrame:
    """The input file's rows: the staircase with a repeated time stamp at each jump."""
    held_torques(steps, start, stop, step)  # validates the staircase
    rows = [(_file_time(start), steps[0][1])]
    for (_, before), (t, after) in zip(steps, steps[1:]):
        rows += [(_file_time(t), before), (_file_time(t), after)]
    rows.append((_file_time(stop), steps[-1][1]))
    return pd.DataFrame(rows, columns=["time", *INPUT_NAMES])


def plant_from_start_values(model_description) -> tuple[PendulumParameters, PendulumState]:
    """Parameters and initial state that the FMU's default start values define.

    The cross-check runs the FMU with its defaults, so the reference must use
    the start values of the modelDescription, not this project's defaults.
    """
    starts = {v.name: v.start for v in model_description.modelVariables}
    names = (*parameter_names(), *_INITIAL_VALUES)
    missing = [n for n in names if starts.get(n) is None]
    if missing:
        raise BundleError(f"the FMU has no start value for {', '.join(missing)}")
    try:
        params = PendulumParameters(**{n: float(starts[n]) for n in parameter_names()})
    except (ParameterError, ValueError) as exc:
        raise BundleError(f"the FMU's default parameters are invalid: {exc}") from exc
    x0 = PendulumState(*(float(starts[n]) for n in _INITIAL_VALUES))
    return params, x0


def reference_solution(
    params: PendulumParameters,
    x0: PendulumState,
    taus: np.ndarray,
    start: float = START_TIME,
    step: float = STEP_SIZE,
) -> pd.DataFrame:
    """Outputs at t_k = start + k step, k = 0..N, by solve_ivp with tau_k held on [t_k, t_k+1].

    Parameters
    ----------
    params : PendulumParameters
    x0 : PendulumState
        State at ``start`` [rad, rad, rad/s, rad/s].
    taus : array of N floats
        Torque [N.m] held over each communication step (:func:`held_torques`).
    start, step : float
        Start time and communication step [s].

    Returns
    -------
    pandas.DataFrame
        Columns ``time`` [s] and the outputs ``theta1 theta2 omega1 omega2``
        and ``tau_applied``: the limited torque that acted over the step that
        ends at t_k (at t_0 the first one), what an importer samples after each
        step, before it sets the next input (the left limit at a jump).
    """
    try:
        from scipy.integrate import solve_ivp
    except ImportError as exc:
        raise BundleError("the reference needs scipy (pip install -e '.[test]')") from exc

    n = len(taus)
    states = np.empty((n + 1, len(STATE_NAMES)))
    states[0] = x0
    for k, tau in enumerate(taus):
        t0, t1 = start + k * step, start + (k + 1) * step
        # Restarting at every communication point puts the torque jumps on
        # step boundaries of the integrator: no error control across a jump.
        sol = solve_ivp(
            lambda _t, y, tau=float(tau): dynamics(y, tau, params),
            (t0, t1),
            states[k],
            method="DOP853",
            rtol=REFERENCE_RTOL,
            atol=REFERENCE_ATOL,
        )
        if not sol.success:
            raise BundleError(f"reference integration failed on [{t0:g}, {t1:g}] s: {sol.message}")
        states[k + 1] = sol.y[:, -1]
    times = [_file_time(start + k * step) for k in range(n + 1)]
    frame = pd.DataFrame(states, columns=list(STATE_NAMES))
    frame.insert(0, "time", times)
    frame[_APPLIED] = [applied_torque(float(tau), params) for tau in (taus[0], *taus)]
    return frame[["time", *OUTPUT_NAMES]]
