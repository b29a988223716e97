"""The specification of a sweep: its grid axes, controllers and Monte Carlo settings
(the axes' names and parsing: :mod:`.axes`).

Specification
-------------
A sweep is a preset (:data:`cosim.config.PRESETS`) plus *axes*, each a name
and a list of values (``--grid NAME=START:STOP:COUNT``, inclusive and evenly
spaced, or ``--grid NAME=v1,v2,...``); the grid points are the Cartesian
product of the axes.  Axis names:

==========================  ================================================
name                        meaning
==========================  ================================================
``theta2_0``, ``lambda_u``  any run setting of :data:`cosim.config.SCENARIO_KEYS`
... (not ``controller``)    with underscores; ``controller`` is ``--controllers``
``plant.NAME``              a parameter of the true plant (the FMU's), NAME one
                            of ``m2 l1 l2 I1 I2 c1 c2 g``
``model_error.NAME``        relative error of one parameter of the controller's
                            model (NAME one of ``m2 l1 l2 I1 I2``); not with
                            Monte Carlo, whose draws set these
``param_error_max``         the Monte Carlo bound E; Monte Carlo only
``encoder_counts``, ...     a sensor setting (:data:`cosim.config.SENSOR_KEYS`:
                            ``encoder_counts`` (0: exact angles), ``noise_std``,
                            ``rate_filter``, ``noise_seed``); their columns
                            follow the run settings when the preset or an
                            axis has a sensor, and only then
``q_theta2``, ``k1``, ...   a parameter of the sweep's controllers other than
                            the SMC variants (whose parameters are the gains);
                            every controller of the sweep must have it
==========================  ================================================

Controllers are named as for ``run`` (:mod:`cosim.registry`): the SMC
variants, ``lqr``, ``PATH.py:Class``, ``module:Class``.  Their parameters
become columns after the model errors (empty for a controller without them);
a parameter set with ``--controller-param NAME=VALUE`` is a one-value axis.

An axis with one value fixes a setting.  Monte Carlo (``monte_carlo`` = N > 0)
adds N *samples* per grid point: sample k draws, independently, a relative
error in [-E, E] for each of m2 l1 l2 I1 I2 of the controller's model
(:attr:`cosim.config.Scenario.model_errors`; they replace ``param_error``).
All draws are made up front from ``numpy.random.default_rng(seed)``, in run
order, so they do not depend on how the runs are distributed.  With
``common_draws`` every grid point takes the first one's draws (scaled by its
own E): the points are compared on the same models, as the controllers are.

Run order
---------
grid points (first axis slowest) x samples x controllers (in the order given).
A sample is run with every controller: the controllers are compared on the
same draws (common random numbers), which keeps the noise of the draws out of
their differences.  The run index is the position in this order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from furuta_model import paper

from controllers import Variant
from cosim import registry
from cosim.config import PRESETS

from .axes import (
    _MODEL_ERROR_AXES,
    _PLANT_AXES,
    _SCENARIO_SETTINGS,
    _SENSOR_SETTINGS,
    ERROR_BOUND,
    GridAxis,
    SweepSpecError,
    axis_names,
    axis_value,
    check_axis_name,
    parse_controllers,
    parse_grid,
)

#: Default Monte Carlo bound E: the paper's 15 % error.
DEFAULT_ERROR_BOUND = paper.MODEL_ERROR
#: Outcome columns, after the scenario columns.
OUTCOME_COLUMNS = (
    "stabilized",
    "diverged_at",
    "settling_theta1",
    "settling_theta2",
    "iae_theta1",
    "iae_theta2",
    "int_tau2",
    "tv_tau",
    "final_theta1",
)

ALL_CONTROLLERS = tuple(v.value for v in Variant)


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs; see the module docstring.

    Attributes
    ----------
    preset : str
        Base scenario (:data:`cosim.config.PRESETS`).
    axes : tuple of GridAxis
        Grid axes; the grid is their Cartesian product (one point if none).
    controllers : tuple of str
        Controller variants, each run on every grid point and sample.
    monte_carlo : int
        Monte Carlo samples per grid point; 0 for none.
    param_error_max : float
        Monte Carlo bound E on the relative model errors [1], unless
        ``param_error_max`` is an axis.
    seed : int
        Seed of ``numpy.random.default_rng`` for the draws.
    common_draws : bool
        Every grid point takes the first point's draws (module docstring).
    t_end : float or None
        Final time of every run [s] (None: the preset's).

    Raises
    ------
    SweepSpecError
        On an inconsistent specification (the message says what).
    """

    preset: str = "demo"
    axes: tuple[GridAxis, ...] = ()
    controllers: tuple[str, ...] = ALL_CONTROLLERS
    monte_carlo: int = 0
    param_error_max: float = DEFAULT_ERROR_BOUND
    seed: int = 0
    t_end: float | None = None
    common_draws: bool = False

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            raise SweepSpecError(f"unknown preset {self.preset!r}; known: {', '.join(PRESETS)}")
        object.__setattr__(self, "axes", tuple(self.axes))
        object.__setattr__(self, "controllers", parse_controllers(",".join(self.controllers)))
        if (
            isinstance(self.monte_carlo, bool)
            or not isinstance(self.monte_carlo, int)
            or self.monte_carlo < 0
        ):
            raise SweepSpecError(
                f"--monte-carlo must be a whole number >= 0, got {self.monte_carlo!r}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise SweepSpecError(f"--seed must be a whole number >= 0, got {self.seed!r}")
        if self.common_draws and not self.monte_carlo:
            raise SweepSpecError("common draws need Monte Carlo (monte_carlo > 0)")
        names = [a.name for a in self.axes]
        for name in names:
            if names.count(name) > 1:
                raise SweepSpecError(f"{name}: the axis is given twice")
        allowed = axis_names(self.monte_carlo > 0)
        params = self.controller_param_names()
        base = (
            *_SCENARIO_SETTINGS,
            *_SENSOR_SETTINGS,
            *_PLANT_AXES,
            *_MODEL_ERROR_AXES,
            ERROR_BOUND,
            "run",
            "sample",
            "controller",
            *OUTCOME_COLUMNS,
        )
        for name in params:
            if name in base:
                raise SweepSpecError(
                    f"a controller parameter is called {name!r}, as a column "
                    f"of the sweep: rename it to sweep this controller"
                )
        for name in names:
            check_axis_name(name, params)
            if name in params and name not in allowed:
                lacking = [c for c in self.controllers if name not in _own_parameters(c)]
                if lacking:
                    raise SweepSpecError(
                        f"{name} is not a parameter of {registry.label(lacking[0])}: a "
                        f"controller parameter axis needs every controller of the sweep to "
                        f"have it (sweep them separately)"
                    )
                continue
            if name not in allowed:
                why = (
                    "Monte Carlo draws the model errors"
                    if self.monte_carlo
                    else "it is the Monte Carlo bound: add --monte-carlo N"
                )
                raise SweepSpecError(f"{name} cannot be swept here: {why}")
        if self.monte_carlo and "param_error" in names:
            raise SweepSpecError(
                "param_error cannot be swept with Monte Carlo: the draws replace it"
            )
        self._check_bound(self.param_error_max)
        for axis in self.axes:
            if axis.name == ERROR_BOUND:
                for value in axis.values:
                    self._check_bound(value)
        if self.t_end is not None:
            if "t_end" in names:
                raise SweepSpecError("t_end is both --t-end and a grid axis")
            if not (math.isfinite(self.t_end) and self.t_end > 0):
                raise SweepSpecError(f"--t-end must be finite and > 0, got {self.t_end!r}")

    @staticmethod
    def _check_bound(value: float) -> None:
        # A relative error must stay > -1 (a model parameter must stay > 0).
        if not (math.isfinite(value) and 0.0 <= value < 1.0):
            raise SweepSpecError(f"{ERROR_BOUND} must be in [0, 1), got {value!r}")

    @property
    def n_points(self) -> int:
        """Number of grid points."""
        return math.prod(len(a.values) for a in self.axes)

    @property
    def n_samples(self) -> int:
        """Monte Carlo samples per grid point (1 without Monte Carlo)."""
        return max(1, self.monte_carlo)

    @property
    def n_runs(self) -> int:
        """Number of runs: points x samples x controllers."""
        return self.n_points * self.n_samples * len(self.controllers)

    def controller_param_names(self) -> tuple[str, ...]:
        """Parameters of the controllers other than the SMC variants, in order, each once."""
        names = []
        for c in self.controllers:
            if not registry.is_smc(c):
                names += [n for n in _own_parameters(c) if n not in names]
        return tuple(names)

    @property
    def uses_sensor(self) -> bool:
        """True if the preset or an axis sets the sensor: its columns are then written.

        Without, the CSV's columns are those of the sweeps before the sensor
        existed (the paper's runs, whose files stay the same).
        """
        return any(a.name in _SENSOR_SETTINGS for a in self.axes) or any(
            k in _SENSOR_SETTINGS for k in PRESETS[self.preset]
        )

    def scenario_columns(self) -> tuple[str, ...]:
        """The CSV's scenario columns, after ``run``."""
        mc = ("sample", ERROR_BOUND) if self.monte_carlo else ()
        sensor = _SENSOR_SETTINGS if self.uses_sensor else ()
        return (
            "controller",
            *mc,
            *_SCENARIO_SETTINGS,
            *sensor,
            *_PLANT_AXES,
            *_MODEL_ERROR_AXES,
            *self.controller_param_names(),
        )

    def columns(self) -> tuple[str, ...]:
        """All CSV columns, in order."""
        return ("run", *self.scenario_columns(), *OUTCOME_COLUMNS)


def _own_parameters(controller: str) -> tuple[str, ...]:
    """Names of the parameters of ``controller`` (the gains for the SMC variants)."""
    return tuple(p.name for p in registry.parameters(controller))


def build_spec(
    grid=(),
    controllers=None,
    controller_params=None,
    *,
    preset: str = "demo",
    monte_carlo: int = 0,
    param_error_max: float | None = None,
    seed: int = 0,
    t_end: float | None = None,
    common_draws: bool = False,
) -> SweepSpec:
    """The :class:`SweepSpec` of ``python -m cosim sweep``'s flags (and of :func:`cosim.sweep`).

    Parameters
    ----------
    grid : iterable of str or GridAxis, or dict
        Axes as ``--grid`` takes them (``"theta2_0=-0.3:0.3:13"``), or a dict of
        name to a sequence of values or to the text after ``=``.
    controllers : str or sequence of str, optional
        ``"smc-sat,lqr"`` or a sequence of names (default: the three SMC variants).
    controller_params : dict, optional
        Controller parameters fixed for the whole sweep (``--controller-param``):
        one-value axes.
    preset, monte_carlo, param_error_max, seed, t_end, common_draws
        As the flags of the same names (``param_error_max`` needs Monte Carlo) and
        :class:`SweepSpec`'s ``common_draws``.

    Raises
    ------
    SweepSpecError
        On any invalid part, before a run.
    """
    if param_error_max is not None and not monte_carlo:
        raise SweepSpecError("--param-error-max needs --monte-carlo N")
    if controllers is None:
        names = ALL_CONTROLLERS
    elif isinstance(controllers, str):
        names = parse_controllers(controllers)
    else:
        names = parse_controllers(",".join(controllers))
    extra = SweepSpec(preset=preset, controllers=names).controller_param_names()
    items = grid.items() if isinstance(grid, dict) else grid
    axes = []
    for item in items:
        if isinstance(item, GridAxis):
            axes.append(item)
        elif isinstance(item, str):
            axes.append(parse_grid(item, extra))
        else:
            name, values = item
            text = values if isinstance(values, str) else ",".join(repr(float(v)) for v in values)
            axes.append(parse_grid(f"{name}={text}", extra))
    for name, value in (controller_params or {}).items():
        if any(a.name == name for a in axes):
            raise SweepSpecError(f"{name} is both --controller-param and a grid axis")
        axes.append(GridAxis(name, (axis_value(name, str(value)),)))
        check_axis_name(name, extra)
    return SweepSpec(
        preset=preset,
        axes=tuple(axes),
        controllers=names,
        monte_carlo=monte_carlo,
        param_error_max=(DEFAULT_ERROR_BOUND if param_error_max is None else param_error_max),
        seed=seed,
        t_end=t_end,
        common_draws=common_draws,
    )
