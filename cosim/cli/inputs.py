"""From parsed arguments to what the master runs: the scenario, the controller's
parameters, the plant's values and the plant FMU, and ``--controller-param help``.

May import what :mod:`cosim.cli` may; :mod:`cosim.cli` and
:mod:`cosim.cli.study_commands` read their arguments through it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cosim.config import make_scenario

from .arguments import HELP
from .exits import EXIT_OK
from .flags import DEFAULT_PRESET, SCENARIO_FLAGS
from .parser import UsageError


def plant_fmu_of(args: argparse.Namespace) -> Path:
    """The ``--fmu`` of the command, or the project's (UsageError if it is not there)."""
    from cosim.plant import FmuNotBuiltError, plant_fmu

    try:
        return plant_fmu(args.fmu)
    except FmuNotBuiltError as exc:
        raise UsageError(str(exc)) from None


def scenario_from_args(args: argparse.Namespace):
    """The Scenario of parsed arguments (preset, then explicit flags)."""
    overrides = {k: getattr(args, k, None) for k in SCENARIO_FLAGS}
    # compare hands its controllers their parameters itself (each takes its own)
    params = controller_params(args) if args.command == "run" else None
    if getattr(args, "catch", None) is not None:
        if "catch" in params:
            raise UsageError("the catch is given twice (--catch and --controller-param catch)")
        params["catch"] = args.catch
    return make_scenario(
        args.preset or DEFAULT_PRESET,
        plant=plant_values(args),
        controller_params=params,
        **overrides,
    )


def controller_params(args: argparse.Namespace) -> dict:
    params = {}
    for name, value in args.controller_param:
        if name == HELP:
            continue
        if name in params:
            raise UsageError(f"--controller-param {name} is given twice")
        params[name] = value
    return params


def plant_values(args: argparse.Namespace) -> dict:
    """The plant parameters of ``--plant-file`` (if given), then ``--plant``."""
    values = {}
    if getattr(args, "plant_file", None) is not None:
        from cosim.identification import FitFileError, read_fit

        try:
            values = read_fit(args.plant_file)
        except FitFileError as exc:
            raise UsageError(str(exc)) from None
    return {**values, **dict(getattr(args, "plant", ()))}


def parameter_help_command(args: argparse.Namespace) -> int:
    """``--controller-param help``: the parameters of each controller, on stdout.

    Each with the value that this command line would run it with (the preset's,
    the flags' and the other ``--controller-param`` settings) beside its default.
    """
    from cosim.config import Scenario, make_scenario
    from cosim.registry import SMC_NAMES, parameter_help
    from cosim.studies.compare import controller_scenarios

    if args.command == "sweep":
        # as the sweep plans its runs: the preset on the default controller
        base = make_scenario(args.preset, controller=Scenario.controller)
        names = tuple(args.controllers or SMC_NAMES)
    else:
        base = scenario_from_args(args)
        names = (base.controller,) if args.command == "run" else tuple(args.controllers)
    params = {} if args.command == "run" else controller_params(args)
    scenarios = (
        {base.controller: base}
        if args.command == "run"
        else controller_scenarios(base, names, params)
    )
    preset = args.preset or DEFAULT_PRESET
    print(
        "\n\n".join(
            parameter_help(name, scen.params, f"preset {preset}")
            for name, scen in scenarios.items()
        )
    )
    return EXIT_OK
