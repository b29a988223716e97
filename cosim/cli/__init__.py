"""Command line of the master: ``python -m cosim {run,system,compare,sweep,report,animate,identify} ...``.

May import :mod:`cosim` and its studies (each command imports its own modules
when it runs, so that ``run`` starts fast).  The parser is
:mod:`cosim.cli.parser`; this module runs the commands and owns the exit
statuses and what is printed.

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

from cosim.config import ScenarioError, make_scenario
from cosim.distribution import MissingExtraError, one_line_for_missing_extras, require

from .parser import DEFAULT_PRESET, HELP, SCENARIO_FLAGS, UsageError, build_parser, subcommands

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_DIVERGED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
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


def _plant_fmu(args: argparse.Namespace) -> Path:
    """The ``--fmu`` of the command, or the project's (UsageError if it is not there)."""
    from cosim.plant import FmuNotBuiltError, plant_fmu

    try:
        return plant_fmu(args.fmu)
    except FmuNotBuiltError as exc:
        raise UsageError(str(exc)) from None


def _sweep_errors(command):
    """``command`` with the sweep's errors turned into exit statuses (2 and 1)."""

    def guarded(args: argparse.Namespace) -> int:
        from cosim.studies.sweep import SweepError, SweepSpecError

        try:
            return command(args)
        except SweepSpecError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_USAGE
        except SweepError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_FAILURE

    return guarded


@_sweep_errors
def _sweep_command(args: argparse.Namespace) -> int:
    from cosim.results import check_writable
    from cosim.studies.sweep import (
        SweepSpecError,
        build_spec,
        open_executor,
        plan_runs,
        read_finished,
        run_sweep,
    )

    grid = args.grid
    if args.plant_file is not None:
        from cosim.identification import plant_axes

        grid = [*plant_axes(_plant_values(args), args.grid), *args.grid]
    spec = build_spec(
        grid,
        args.controllers,
        _controller_params(args),
        preset=args.preset,
        monte_carlo=args.monte_carlo,
        param_error_max=args.param_error_max,
        seed=args.seed,
        t_end=args.t_end,
    )
    # Everything that can be refused is checked before a cluster is started.
    runs = plan_runs(spec)
    fmu = _plant_fmu(args)
    check_writable(args.out)
    workers = args.workers
    if args.out.is_file() and args.out.stat().st_size > 0:
        if args.resume:
            if len(read_finished(args.out, spec, runs)) == len(runs):
                workers = 0  # nothing left to run: no cluster
        elif not args.overwrite:
            raise SweepSpecError(
                f"{args.out} exists: pass --resume to continue it or --overwrite to replace it"
            )
    with open_executor(workers, None if workers == 0 else args.scheduler) as executor:
        print(
            f"sweep: {spec.n_runs} runs ({spec.n_points} grid points x {spec.n_samples} "
            f"samples x {len(spec.controllers)} controllers) {executor.description}",
            file=sys.stderr,
        )
        summary = run_sweep(
            spec,
            args.out,
            fmu,
            executor,
            resume=args.resume,
            overwrite=args.overwrite,
            progress=not args.no_progress,
        )
    rate = summary.done / summary.wall_time if summary.wall_time > 0 else float("nan")
    print(
        f"wrote {summary.skipped + summary.done} of {summary.total} runs to {summary.path} "
        f"({summary.skipped} kept, {summary.done} run in {summary.wall_time:.1f} s, "
        f"{rate:.1f} runs/s; stabilized {summary.stabilized} of {summary.done})"
    )
    if summary.failed:
        index, message = summary.failed[0]
        print(
            f"error: {len(summary.failed)} runs failed (first: run {index}: {message}); "
            f"--resume runs them again",
            file=sys.stderr,
        )
        return EXIT_FAILURE
    return EXIT_OK


@_sweep_errors
def _report_command(args: argparse.Namespace) -> int:
    from cosim.studies.report import ReportConfig, build_report, check_config

    config = ReportConfig(
        basin_points=args.basin,
        mc_samples=args.mc_samples,
        mc_bounds=args.mc_bounds,
        seed=args.seed,
        t_end=args.t_end,
    )
    check_config(config)
    path = build_report(
        config,
        args.out_dir,
        _plant_fmu(args),
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        progress=not args.no_progress,
    )
    print(f"wrote {path}")
    return EXIT_OK


def scenario_from_args(args: argparse.Namespace):
    """The Scenario of parsed arguments (preset, then explicit flags)."""
    overrides = {k: getattr(args, k, None) for k in SCENARIO_FLAGS}
    # compare hands its controllers their parameters itself (each takes its own)
    params = _controller_params(args) if args.command == "run" else None
    if getattr(args, "catch", None) is not None:
        if "catch" in params:
            raise UsageError("the catch is given twice (--catch and --controller-param catch)")
        params["catch"] = args.catch
    return make_scenario(
        args.preset or DEFAULT_PRESET,
        plant=_plant_values(args),
        controller_params=params,
        **overrides,
    )


def _controller_params(args: argparse.Namespace) -> dict:
    params = {}
    for name, value in args.controller_param:
        if name == HELP:
            continue
        if name in params:
            raise UsageError(f"--controller-param {name} is given twice")
        params[name] = value
    return params


def _parameter_help(args: argparse.Namespace) -> int:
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
    params = {} if args.command == "run" else _controller_params(args)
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
    fmu = _plant_fmu(args) if args.backend == "fmu" else None
    out = check_writable(args.out or Path("results") / f"{label(scenario.controller)}.csv")
    result = simulate(scenario, fmu, args.backend, interface=args.interface, rtol=args.rtol)
    write_rows(result.rows, result.names, out)
    return _finished(result)


def _compare_command(args: argparse.Namespace) -> int:
    from cosim.studies.compare import compare, format_table

    scenario = scenario_from_args(args)
    fmu = _plant_fmu(args) if args.backend == "fmu" else None
    done = compare(
        scenario,
        args.out_dir,
        backend=args.backend,
        fmu=fmu,
        controllers=args.controllers,
        controller_params=_controller_params(args),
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


def _plant_values(args: argparse.Namespace) -> dict:
    """The plant parameters of ``--plant-file`` (if given), then ``--plant``."""
    values = {}
    if getattr(args, "plant_file", None) is not None:
        from cosim.identification import FitFileError, read_fit

        try:
            values = read_fit(args.plant_file)
        except FitFileError as exc:
            raise UsageError(str(exc)) from None
    return {**values, **dict(getattr(args, "plant", ()))}


def _identify_command(args: argparse.Namespace) -> int:
    from furuta_model import ParameterError

    from cosim.identification import (
        FitFileError,
        FitSettingError,
        IdentifiabilityWarning,
        RecordingError,
        identify,
        summary,
    )

    figure = args.figure if args.figure is not None else args.out.with_suffix(".png")
    if figure.resolve() == args.out.resolve():
        raise UsageError(f"--figure and --out are the same file: {figure}")
    import warnings

    try:
        with warnings.catch_warnings():
            # the summary says it, with the rest
            warnings.simplefilter("ignore", IdentifiabilityWarning)
            fit = identify(
                args.data,
                args.fit,
                dict(args.fix),
                start=dict(args.start),
                columns=dict(args.column),
                signs=dict(args.sign),
                offsets=dict(args.offset),
                fmu=args.fmu,
                out=args.out,
                figure=figure,
                horizons=args.horizons,
                starts=args.starts,
                arm_sign=args.arm_sign,
                seed=args.seed,
                workers=args.workers,
                progress=True,
            )
    except (RecordingError, FitSettingError, FitFileError, ParameterError) as exc:
        raise UsageError(str(exc)) from None
    print(summary(fit))
    print(
        f"fit in {fit['fit_seconds']:.1f} s ({fit['simulations']} simulations); "
        f"wrote {args.out} and {figure}"
    )
    return EXIT_OK


def _animate_command(args: argparse.Namespace) -> int:
    from cosim.studies.animate import command

    return command(args)


_COMMANDS = {
    "run": _run_command,
    "system": _system_command,
    "sweep": _sweep_command,
    "report": _report_command,
    "animate": _animate_command,
    "compare": _compare_command,
    "identify": _identify_command,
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
            return _parameter_help(args)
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
