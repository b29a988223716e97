"""The fit: ``scipy.optimize.least_squares`` of the plant's parameters and initial state.

The residuals are the angles' differences (simulated minus measured) at every
sample, theta1's then theta2's, in rad.  A long oscillating record has many
local minima in the parameters (a period that is slightly off puts the
simulated swing half a cycle out of phase after a few seconds), so the fit
goes the way the field does it:

* **growing horizons**: the first fit sees only the first part of the
  recording (by default a tenth), where a start that is far off still has the
  right phase; each later fit starts from the one before on a longer part,
  up to the whole recording;
* **multi-start**: ``starts`` starting points, the given one and ``starts - 1``
  drawn log-uniformly within a factor of 2 of it (seeded), each through all
  horizons; the lowest cost wins;
* **both arm signs**: a rig's positive arm sense may be either of the model's
  (see :mod:`furuta_model.dynamics`: the paper's convention is this model's
  with theta1 -> -theta1); each is fitted, and the lower cost decides.

The parameters are bounded below as :data:`furuta_model.parameters.RANGES`
says (> 0 or >= 0); the unknowns are scaled by their starting values.
scipy is imported here, on use (it is in the ``studies`` extra).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from furuta_model import PendulumParameters, PendulumState, parameter_names
from furuta_model.parameters import RANGES, parameter_info

from .recording import Recording

#: Parameters a fit may estimate (tau_max is a limit, not a property of the motion).
FITTABLE = tuple(n for n in parameter_names() if n != "tau_max")
#: The default fitted set: the lengths, inertias and both frictions (l1 l2 I1 I2 c1
#: c2 fc1 fc2, by their units); m2, g and omega_c fixed (with m2 fixed, the scale
#: of the inertia terms is fixed even without torque).
DEFAULT_FIT = tuple(
    n for n in FITTABLE if parameter_info(n)["unit"] in ("m", "kg.m2", "N.m.s/rad", "N.m")
)
#: The default growing horizons, as fractions of the recording's duration.
DEFAULT_HORIZONS = (0.1, 0.3, 1.0)
#: Residual of an angle past the point where the plant discarded a step [rad]:
#: larger than any fit's error, so a diverging parameter set is never preferred.
DISCARDED_RESIDUAL = 10.0
#: Arm sign choices: +1 (the recording's theta1 is the model's), -1 (it is
#: the model's -theta1, and its torque -tau), or both (fit each, keep the better).
ARM_SIGNS = {"+1": (1,), "-1": (-1,), "both": (1, -1)}
#: Relative finite-difference step of the Jacobian (the simulation is exact to
#: rounding, so 1e-6 keeps both truncation and rounding error small).
DIFF_STEP = 1e-6
#: ftol, xtol and gtol of each least-squares fit: the angles' noise (0.02 rad and
#: more on a rig) makes a relative change of the cost below 1e-6 meaningless,
#: and the default 1e-8 costs twice the simulations for the same angles.
TOLERANCE = 1e-6
#: Scale of a parameter whose start value is 0: only the frictions (>= 0) may
#: start there, and 1e-3 [N.m.s/rad, N.m] is a small rig's size of them.
ZERO_START_SCALE = 1e-3


#: Units that carry a mass: every term of the equations of motion is one such
#: parameter times lengths, g and rates (:mod:`cosim.identification.analysis`).
_MASS_UNITS = ("kg", "kg.m2", "N.m.s/rad", "N.m")
#: Parameters scaled together by the free-swing symmetry (:mod:`cosim.identification.analysis`):
#: the fittable ones whose unit carries a mass (m2, I1, I2, c1, c2, fc1, fc2).
SCALE_SET = tuple(n for n in FITTABLE if parameter_info(n)["unit"] in _MASS_UNITS)


class FitSettingError(ValueError):
    """The requested fit cannot be made (unknown or repeated names, too few samples...)."""


@dataclass(frozen=True)
class FitOptions:
    """What to fit and how.

    Attributes
    ----------
    fit : tuple of str
        Parameters to estimate (:data:`FITTABLE`).
    fix : dict
        Fixed values of other parameters (the rest keep their defaults).
    start : dict
        Starting values of fitted parameters (default: their defaults).
    horizons : tuple of float
        Growing horizons, fractions of the duration in (0, 1], the last 1
        (default 0.1, 0.3, 1).
    starts : int
        Starting points per arm sign (1: only ``start``).
    arm_sign : str
        ``"both"``, ``"+1"`` or ``"-1"`` (:data:`ARM_SIGNS`).
    seed : int
        Seed of the multi-start draws.
    """

    fit: tuple = DEFAULT_FIT
    fix: dict = field(default_factory=dict)
    start: dict = field(default_factory=dict)
    horizons: tuple = DEFAULT_HORIZONS
    starts: int = 1
    arm_sign: str = "both"
    seed: int = 0

    def __post_init__(self) -> None:
        fit = tuple(self.fit)
        object.__setattr__(self, "fit", fit)
        if not fit:
            raise FitSettingError("no parameter to fit: --fit needs at least one name")
        for name in (*fit, *self.fix, *self.start):
            if name not in parameter_names():
                raise FitSettingError(
                    f"unknown plant parameter {name!r}; known: {', '.join(parameter_names())}"
                )
        if len(set(fit)) != len(fit):
            raise FitSettingError(f"a parameter is fitted twice in {','.join(fit)}")
        for name in fit:
            if name not in FITTABLE:
                raise FitSettingError(f"{name} cannot be fitted (fittable: {', '.join(FITTABLE)})")
        both = sorted(set(fit) & set(self.fix))
        if both:
            raise FitSettingError(f"{both[0]} is both fitted and fixed")
        stray = sorted(set(self.start) - set(fit))
        if stray:
            raise FitSettingError(f"a start value is given for {stray[0]}, which is not fitted")
        horizons = tuple(float(h) for h in self.horizons)
        object.__setattr__(self, "horizons", horizons)
        if (
            not horizons
            or any(not (0.0 < h <= 1.0) for h in horizons)
            or list(horizons) != sorted(horizons)
            or horizons[-1] != 1.0
        ):
            raise FitSettingError(
                f"horizons must increase within (0, 1] and end at 1, got "
                f"{','.join(f'{h:g}' for h in horizons)}"
            )
        if isinstance(self.starts, bool) or not isinstance(self.starts, int) or self.starts < 1:
            raise FitSettingError(f"starts must be a whole number >= 1, got {self.starts!r}")
        if self.arm_sign not in ARM_SIGNS:
            raise FitSettingError(
                f"arm sign must be one of {', '.join(ARM_SIGNS)}, got {self.arm_sign!r}"
            )
        # The fixed and start values must make a valid plant (the name in the message).
        PendulumParameters().with_values(**self.fix, **self.start)

    @property
    def base(self) -> PendulumParameters:
        """The defaults with the fixed values."""
        return PendulumParameters().with_values(**self.fix)

    def as_dict(self) -> dict:
        return {
            "fit": list(self.fit),
            "fix": dict(self.fix),
            "start": dict(self.start),
            "horizons": list(self.horizons),
            "starts": self.starts,
            "arm_sign": self.arm_sign,
            "seed": self.seed,
        }


@dataclass
class Candidate:
    """One fit: an arm sign and a starting point, through every horizon."""

    arm_sign: int
    start_index: int
    z: np.ndarray  #: scaled unknowns at the optimum
    cost: float  #: half the sum of squared residuals [rad^2]
    rms: dict  #: per angle [rad]
    nfev: int  #: simulations of the fit (Jacobian columns included)
    converged: bool = True  #: the last horizon's solver met a tolerance (not its limit)


class Problem:
    """The residuals of one recording (in one arm sign) as a function of the scaled unknowns.

    The unknowns are the fitted parameters, then the initial state
    (theta1_0, theta2_0, omega1_0, omega2_0); each is its physical value over
    its scale.
    """

    def __init__(self, simulator, recording: Recording, options: FitOptions, arm_sign: int):
        self.sim = simulator
        self.rec = recording
        self.options = options
        self.sign = arm_sign
        self.base = options.base
        self.names = options.fit
        start = self.base.with_values(**options.start)
        p0 = np.array([getattr(start, n) for n in self.names], dtype=float)
        self.scale = np.array([abs(v) if v != 0.0 else ZERO_START_SCALE for v in p0] + [1.0] * 4)
        self.z0 = np.concatenate([p0, initial_state_guess(recording, arm_sign)]) / self.scale
        lower = [
            0.0 if RANGES[parameter_info(n)["range"]].inclusive else 1e-9 * s
            for n, s in zip(self.names, self.scale)
        ]
        self.lower = np.array(lower + [-np.inf] * 4) / self.scale
        self.upper = np.full(len(self.z0), np.inf)
        # Where the equations leave the scale free (a free swing, the whole scaled
        # set fitted), its first member is held at its start value while fitting:
        # the others then follow as ratios to it, and the solver does not wander
        # along a direction that changes nothing.  The analysis still sees it.
        self.free = np.ones(len(self.z0), dtype=bool)
        self.held = None
        if scale_structurally_free(self):
            self.held = next(n for n in self.names if n in SCALE_SET)
            self.free[self.names.index(self.held)] = False
        self.measured = (arm_sign * recording.theta1, recording.theta2)
        self.tau = arm_sign * recording.tau

    @property
    def n_unknowns(self) -> int:
        return len(self.z0)

    def unpack(self, z) -> tuple[PendulumParameters, PendulumState]:
        x = np.asarray(z, dtype=float) * self.scale
        k = len(self.names)
        params = self.base.with_values(**{n: float(v) for n, v in zip(self.names, x[:k])})
        return params, PendulumState(*map(float, x[k:]))

    def residuals(self, z, n: int | None = None) -> np.ndarray:
        """Simulated minus measured angles of the first ``n`` samples (default all) [rad]."""
        n = len(self.rec) if n is None else n
        try:
            params, x0 = self.unpack(z)
        except ValueError:  # a parameter outside its range (a finite-difference probe)
            return np.full(2 * n, DISCARDED_RESIDUAL)
        th1, th2, _ = self.sim.angles(params, x0, self.rec.time[:n], self.tau[:n])
        r = np.concatenate([th1 - self.measured[0][:n], th2 - self.measured[1][:n]])
        r[~np.isfinite(r)] = DISCARDED_RESIDUAL
        return r

    def rms(self, z) -> dict:
        r = self.residuals(z).reshape(2, -1)
        return {
            "theta1": float(np.sqrt(np.mean(r[0] ** 2))),
            "theta2": float(np.sqrt(np.mean(r[1] ** 2))),
        }

    def horizon_samples(self, fraction: float) -> int:
        t = self.rec.time
        end = t[0] + fraction * (t[-1] - t[0])
        n = int(np.searchsorted(t, end * (1 + 1e-12) if end > 0 else end, side="right"))
        return max(min(len(t), self.n_unknowns + 1), n)

    def solve(self, z0, n: int, max_nfev: int | None = None) -> np.ndarray:
        """The least-squares optimum over the first ``n`` samples from ``z0`` (held
        unknowns stay as they are)."""
        from scipy.optimize import least_squares

        z = np.clip(z0, self.lower, self.upper)
        free = self.free

        def residuals(y):
            full = z.copy()
            full[free] = y
            return self.residuals(full, n)

        result = least_squares(
            residuals,
            z[free],
            bounds=(self.lower[free], self.upper[free]),
            diff_step=DIFF_STEP,
            x_scale=1.0,
            ftol=TOLERANCE,
            xtol=TOLERANCE,
            gtol=TOLERANCE,
            max_nfev=max_nfev,
            method="trf",
        )
        z[free] = result.x
        self.converged = bool(result.status > 0)  # 0: the evaluation limit was reached
        return z


def scale_structurally_free(problem: Problem) -> bool:
    """True if no torque acts and every parameter of :data:`SCALE_SET` that is not zero is
    fitted: the scale of the inertia terms is then undetermined by the equations alone."""
    if problem.rec.excited:
        return False
    fixed = [n for n in SCALE_SET if n not in problem.names and getattr(problem.base, n) != 0.0]
    return not fixed and any(n in problem.names for n in SCALE_SET)


def initial_state_guess(recording: Recording, arm_sign: int = 1) -> np.ndarray:
    """The initial state from the first samples: the first angles, the rates of a line
    through the first three samples (the first two if there are only two)."""
    m = min(3, len(recording))
    t = recording.time[:m] - recording.time[0]
    state = []
    for sign, angle in ((arm_sign, recording.theta1), (1, recording.theta2)):
        slope = np.polyfit(t, angle[:m], 1)[0]
        state.append((sign * angle[0], sign * slope))
    (th1, w1), (th2, w2) = state
    return np.array([th1, th2, w1, w2], dtype=float)


def starting_points(problem: Problem, starts: int, seed: int) -> list[np.ndarray]:
    """The given start and ``starts - 1`` draws within a factor 2 of its parameters."""
    rng = np.random.default_rng(seed)
    k = len(problem.names)
    points = [problem.z0.copy()]
    for _ in range(starts - 1):
        z = problem.z0.copy()
        factors = np.exp(rng.uniform(-math.log(2.0), math.log(2.0), size=k))
        z[:k] = np.where(z[:k] != 0.0, z[:k] * factors, factors)
        points.append(z)
    return points


def fit_candidate(
    simulator, recording: Recording, options: FitOptions, sign: int, start_index: int
) -> Candidate:
    """One (arm sign, start) fit through the growing horizons."""
    problem = Problem(simulator, recording, options, sign)
    z = starting_points(problem, options.starts, options.seed)[start_index]
    runs = simulator.runs
    for fraction in options.horizons:
        z = problem.solve(z, problem.horizon_samples(fraction))
    cost = 0.5 * float(np.sum(problem.residuals(z) ** 2))
    return Candidate(
        sign, start_index, z, cost, problem.rms(z), simulator.runs - runs, problem.converged
    )


def _fit_in_worker(
    fmu, recording: Recording, options: FitOptions, sign: int, start_index: int
) -> Candidate:
    """:func:`fit_candidate` in a worker process, on an FMU instance of its own."""
    from .simulate import Simulator

    with Simulator(fmu) as sim:
        return fit_candidate(sim, recording, options, sign, start_index)


def fit_candidates(
    fmu, recording: Recording, options: FitOptions, workers: int = 1, progress=None
) -> list[Candidate]:
    """Every (arm sign, start) fit, lowest cost first.

    With ``workers`` > 1 the fits run in that many processes (each with its own
    FMU instance); each fit is the same as in this process, so the result is too.
    """
    from .simulate import Simulator

    jobs = [(sign, i) for sign in ARM_SIGNS[options.arm_sign] for i in range(options.starts)]
    candidates = []
    if workers > 1 and len(jobs) > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        # spawn: a worker starts clean, without the FMU library the parent may hold
        with ProcessPoolExecutor(
            min(workers, len(jobs)), mp_context=multiprocessing.get_context("spawn")
        ) as pool:
            futures = [pool.submit(_fit_in_worker, fmu, recording, options, *job) for job in jobs]
            for future in as_completed(futures):
                candidates.append(future.result())
                if progress is not None:
                    progress(candidates[-1])
    else:
        with Simulator(fmu) as sim:
            for job in jobs:
                candidates.append(fit_candidate(sim, recording, options, *job))
                if progress is not None:
                    progress(candidates[-1])
    # the same order whatever finished first: cost, then sign and start
    candidates.sort(key=lambda c: (c.cost, -c.arm_sign, c.start_index))
    return candidates


__all__ = [
    "ARM_SIGNS",
    "Candidate",
    "DEFAULT_FIT",
    "DEFAULT_HORIZONS",
    "FITTABLE",
    "FitOptions",
    "FitSettingError",
    "Problem",
    "SCALE_SET",
    "fit_candidate",
    "fit_candidates",
    "initial_state_guess",
    "scale_structurally_free",
    "starting_points",
]
