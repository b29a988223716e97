"""Command line of the master:
``python -m cosim {run,system,compare,sweep,report,animate,identify} ...``.

May import :mod:`cosim` and its studies (each command imports its own modules
when it runs, so that ``run`` starts fast).  The parser is
:mod:`cosim.cli.parser`; this module runs the commands ``run``, ``system`` and
``compare`` (the studies' in :mod:`cosim.cli.study_commands`, the reading of
the arguments in :mod:`cosim.cli.inputs`) and owns the exit statuses
(:mod:`cosim.cli.exits`) and what is printed.

Exit status
-----------
0  the run (or every run of ``compare``, ``sweep`` or ``report``) finished; a
   diverged run of ``sweep`` is a result, not a failure
1  the FMU or the program failed (message on stderr); ``sweep``: some runs
   failed or the cluster was lost (the finished rows are kept); a module of an
   extra that is not installed: one line naming the extra, nothing written
2  usage or invalid input: one line on stderr, nothing written
3  ``run`` and ``system`` only: the closed loop diverged; the CSV up to the divergence
   row is kept
130  interrupted (Ctrl-C) at a step boundary, never inside an FMU: one line
   ``interrupted at t = ... s``, no file half-written; ``sweep`` keeps every
   finished row
143  terminated (SIGTERM), as 130
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.config import ScenarioError
from cosim.distribution import MissingExtraError, one_line_for_missing_extras, require

from .exits import EXIT_DIVERGED, EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE
from .inputs import controller_params, parameter_help_command, plant_fmu_of, scenario_from_args
from .parser import HELP, UsageError, build_parser, subcommands
from .study_commands import animate_command, identify_command, report_command, sweep_command

#: ``python -m cosim --help``'s description (plain text: argparse prints it as it is).
DESCRIPTION = (
    "The co-simulation master of the Furuta pendulum FMUs: closed-loop runs, "
    "systems of FMUs, comparisons, sweeps, the reproduction report and animations."
)
#: The flags of ``run`` that its alias ``run --system SSP`` (``system SSP``) takes; it
#: refuses every other one.
SYSTEM_FLAGS = ("system", "coupling", "out")

__all__ = [
    "EXIT_DIVERGED",
    "EXIT_FAILURE",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "UsageError",
    "build_parser",
    "main",
    "scenario_from_args",
]


def report_divergence(result, label: str = "") -> None:
    """Say on stderr where and why a run diverged."""
    prefix = f"{label}: " if label else ""
    print(f"{prefix}diverged at t = {result.diverged_at:.10g} s ({result.reason})", file=sys.stderr)


def _system_command(args: argparse.Namespace) -> int:
    """``system SSP``: the system's own scenario, the project's master."""
    from cosim.results import check_writable, write_rows
    from cosim.system import SystemFileError, run_ssp

    if not args.ssp.is_file():
        raise UsageError(f"system file not found: {args.ssp}")
    out = check_writable(args.out or Path("results") / f"{args.ssp.stem}.csv")
    try:
        result = run_ssp(args.ssp, args.coupling)
    except SystemFileError as exc:
        raise UsageError(str(exc)) from exc
    write_rows(result.rows, result.names, out)
    return _finished(result)


def _system_alias(args: argparse.Namespace) -> int:
    """``run --system SSP``: ``system SSP``, refusing the flags of run that do not apply."""
    # Every flag of run but SYSTEM_FLAGS sets the scenario or the plant, which
    # the system file holds: one given (not at its default) is refused.
    run_parser = subcommands(build_parser("run"))["run"]
    given = [
        a.option_strings[0]
        for a in run_parser._actions
        if a.option_strings
        and a.dest not in (*SYSTEM_FLAGS, "help")
        and getattr(args, a.dest) != a.default
    ]
    if given:
        raise UsageError(
            f"--system takes its scenario from the system file; {given[0]} does not apply"
        )
    return _system_command(
        argparse.Namespace(ssp=args.system, coupling=args.coupling, out=args.out)
    )


def _finished(result) -> int:
    if result.diverged:
        report_divergence(result)
        return EXIT_DIVERGED
    return EXIT_OK


def _run_command(args: argparse.Namespace) -> int:
    from cosim.api import simulate
    from cosim.registry import label
    from cosim.results import check_writable, write_rows

    if args.system is not None:
        return _system_alias(args)
    scenario = scenario_from_args(args)
    fmu = plant_fmu_of(args) if args.backend == "fmu" else None
    out = check_writable(args.out or Path("results") / f"{label(scenario.controller)}.csv")
    result = simulate(scenario, fmu, args.backend, interface=args.interface, rtol=args.rtol)
    write_rows(result.rows, result.names, out)
    return _finished(result)


def _compare_command(args: argparse.Namespace) -> int:
    from cosim.studies.compare import compare, format_table

    scenario = scenario_from_args(args)
    fmu = plant_fmu_of(args) if args.backend == "fmu" else None
    done = compare(
        scenario,
        args.out_dir,
        backend=args.backend,
        fmu=fmu,
        controllers=args.controllers,
        controller_params=controller_params(args),
        figure=not args.no_figure,
    )
    for name, result in done.runs.items():
        if result.diverged:
            report_divergence(result, done.labels[name])
    print(format_table(done.metrics))
    written = [str(p) for p in (*done.csvs.values(), done.plot) if p is not None]
    print(
        f"wrote {', '.join(written[:-1])} and {written[-1]}"
        if len(written) > 1
        else f"wrote {written[0]}"
    )
    return EXIT_OK


_COMMANDS = {
    "run": _run_command,
    "system": _system_command,
    "sweep": sweep_command,
    "report": report_command,
    "animate": animate_command,
    "compare": _compare_command,
    "identify": identify_command,
}
#: What each command imports from an extra, checked before it starts (any other
#: missing module of an extra, scipy for the LQR, is reported where it is imported).
_NEEDS = {
    "compare": ("compare's figure (--no-figure: the CSVs without it)", ("matplotlib",)),
    "animate": ("animate", ("matplotlib", "PIL")),
    "sweep": ("sweep", ("distributed", "tqdm")),
    "report": ("report", ("distributed", "tqdm", "matplotlib")),
    "identify": ("identify", ("scipy",)),
}


@one_line_for_missing_extras
def main(argv: list[str] | None = None) -> int:
    # Only what every command needs is imported here; each command imports its
    # own modules and turns their errors into exit statuses.
    from cosim.fmu import FmuError
    from cosim.plant import PlantSettingError
    from cosim.registry import ControllerFailure, ControllerSpecError
    from cosim.results import ResultFileError

    argv = sys.argv[1:] if argv is None else list(argv)
    # The first word that is not an option is the subcommand (the top level has
    # no option that takes a value).
    command = next((a for a in argv if not a.startswith("-")), None)
    try:
        args = build_parser(command, DESCRIPTION).parse_args(argv)
        if any(name == HELP for name, _ in getattr(args, "controller_param", [])):
            return parameter_help_command(args)
        if args.command in _NEEDS and not getattr(args, "no_figure", False):
            what, modules = _NEEDS[args.command]
            require(what, *modules)
        return _COMMANDS[args.command](args)
    except (
        UsageError,
        ScenarioError,
        ResultFileError,
        ControllerSpecError,
        PlantSettingError,
    ) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (FmuError, ControllerFailure, MissingExtraError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt as exc:
        from cosim.interrupts import exit_status

        t, runs = getattr(exc, "time", None), getattr(exc, "sweep_runs", None)
        if runs is not None:
            print(f"interrupted: {runs[0]} of {runs[1]} runs in {runs[2]}", file=sys.stderr)
        else:
            print("interrupted" if t is None else f"interrupted at t = {t:.10g} s", file=sys.stderr)
        return exit_status(exc)
