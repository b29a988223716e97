"""The study commands of the command line: ``sweep``, ``report``, ``identify`` and
``animate``, each turning its study's errors into exit statuses.

May import what :mod:`cosim.cli` may; each command imports its study's modules
when it runs (numpy, Dask, scipy are not paid for by ``run``).
"""

from __future__ import annotations

import argparse
import sys

from .exits import EXIT_FAILURE, EXIT_OK, EXIT_USAGE
from .inputs import controller_params, plant_fmu_of, plant_values
from .parser import UsageError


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
def sweep_command(args: argparse.Namespace) -> int:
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

        grid = [*plant_axes(plant_values(args), args.grid), *args.grid]
    spec = build_spec(
        grid,
        args.controllers,
        controller_params(args),
        preset=args.preset,
        monte_carlo=args.monte_carlo,
        param_error_max=args.param_error_max,
        seed=args.seed,
        t_end=args.t_end,
    )
    # Everything that can be refused is checked before a cluster is started.
    runs = plan_runs(spec)
    fmu = plant_fmu_of(args)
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
def report_command(args: argparse.Namespace) -> int:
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
        plant_fmu_of(args),
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        progress=not args.no_progress,
    )
    print(f"wrote {path}")
    return EXIT_OK


def identify_command(args: argparse.Namespace) -> int:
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


def animate_command(args: argparse.Namespace) -> int:
    from cosim.studies.animate import command

    return command(args)
