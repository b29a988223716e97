"""The flag groups that several subcommands share: the scenario's (``run``,
``compare``), the sensor's, the controller's parameters, the Dask cluster's
(``sweep``, ``report``).

May import what :mod:`cosim.cli.parser` may (the project's packages and
:mod:`cosim.cli.arguments`); the parsers of :mod:`cosim.cli.parser` and
:mod:`cosim.cli.study_parsers` add these groups.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from furuta_model import paper, parameter_names

from controllers import gain_names
from cosim.config import PRESETS
from cosim.plant import BACKENDS, DEFAULT_PLANT
from cosim.registry import BUILTINS
from cosim.variables import initial_state_units

from .arguments import controller_param, count, nonnegative, plant_assignment, positive_count

#: The forms a controller may be named in (the help of --controller and --controllers).
CONTROLLER_FORMS = f"{', '.join(BUILTINS)}, PATH.py:ClassName or package.module:ClassName"
#: The help of --fmu where it names the plant FMU.
FMU_HELP = (
    f"plant FMU (default: the native edition {DEFAULT_PLANT.as_posix()}, in a clone's "
    f"build/, else the one the package carries)"
)


#: The scenario settings that ``run`` and ``compare`` take as flags (their dest names).
SCENARIO_FLAGS = (
    "controller",
    *initial_state_units(),
    "theta1_ref",
    "param_error",
    *gain_names(),
    "t_end",
    "step",
    "encoder_counts",
    "noise_std",
    "rate_filter",
    "noise_seed",
)


def add_controller_param_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--controller-param",
        type=controller_param,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a parameter of the controller (repeatable); "
        "'--controller-param help' lists them with the values this command "
        "line gives them, their defaults and units",
    )


#: The preset of ``run`` and ``compare`` when none is given.  Their ``--preset``
#: defaults to None, so that ``run --system`` can tell that it was given.
DEFAULT_PRESET = "demo"


def add_scenario_flags(p: argparse.ArgumentParser, with_controller: bool) -> None:
    p.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default=None,
        help=f"base scenario (default: {DEFAULT_PRESET}); explicit flags override it",
    )
    if with_controller:
        p.add_argument(
            "--controller",
            default=None,
            metavar="NAME",
            help=f"controller: {CONTROLLER_FORMS} (default: smc-ann)",
        )
    add_controller_param_flag(p)
    for name, unit in {**initial_state_units(), "theta1_ref": "rad"}.items():
        p.add_argument(f"--{name.replace('_', '-')}", type=float, metavar="X", help=f"[{unit}]")
    p.add_argument(
        "--param-error",
        type=float,
        metavar="E",
        help=f"relative error of the controller's m2 l1 l2 I1 I2 (paper: {paper.MODEL_ERROR:g})",
    )
    for name in gain_names():
        p.add_argument(
            f"--{name.replace('_', '-')}", type=float, metavar="X", help="gain of the SMC variants"
        )
    p.add_argument("--t-end", type=float, metavar="S", help="final time [s]")
    p.add_argument(
        "--step",
        type=float,
        metavar="H",
        help=f"communication step = controller period [s] (default {paper.STEP:g})",
    )
    p.add_argument(
        "--plant",
        type=plant_assignment,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help=f"plant parameter ({', '.join(parameter_names())})",
    )
    p.add_argument(
        "--plant-file",
        type=Path,
        default=None,
        metavar="FIT.json",
        help="plant parameters from a fit of 'identify' (--plant overrides them)",
    )
    add_sensor_flags(p)
    p.add_argument("--fmu", type=Path, default=None, help=FMU_HELP)
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="fmu",
        help="fmu: the FMU through fmpy; python: the same slave in-process",
    )


def add_sensor_flags(p: argparse.ArgumentParser) -> None:
    """The sensor of cosim.sensor: what the controller sees (the CSV logs the true state)."""
    p.add_argument(
        "--encoder-counts",
        type=positive_count,
        default=None,
        metavar="N",
        help="encoder counts per revolution quantising theta1 and theta2 as the "
        "controller sees them (default: exact angles)",
    )
    p.add_argument(
        "--noise-std",
        type=nonnegative("rad"),
        default=None,
        metavar="SIGMA",
        help="standard deviation of the angle noise [rad] (default 0)",
    )
    p.add_argument(
        "--rate-filter",
        type=nonnegative("s"),
        default=None,
        metavar="TAU",
        help="time constant of the rates' filtered difference [s] (default 0: "
        "the raw difference); any sensor flag makes the rates estimated",
    )
    p.add_argument(
        "--noise-seed",
        type=count,
        default=None,
        metavar="S",
        help="seed of the angle noise (default 0)",
    )


def add_cluster_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers",
        type=count,
        default=None,
        metavar="N",
        help="LocalCluster workers, one process each (default: the core count; "
        "0: run in this process without Dask)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="use the existing Dask cluster at ADDRESS (tcp://host:port) instead",
    )
    p.add_argument("--fmu", type=Path, default=None, help=FMU_HELP)
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
