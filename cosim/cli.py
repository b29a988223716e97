"""Command line of the master: ``python -m cosim {run,compare,sweep,report,animate} ...``.

Exit status
-----------
0  the run (or every run of ``compare``, ``sweep`` or ``report``) finished; a
   diverged run of ``sweep`` is a result, not a failure
1  the FMU or the program failed (message on stderr); ``sweep``: some runs
   failed or the cluster was lost (the finished rows are kept)
2  usage or invalid input: one line on stderr, nothing written
3  ``run`` only: the closed loop diverged; the CSV up to the divergence row is kept
130  interrupted (Ctrl-C); ``sweep`` keeps every finished row
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from controllers import gain_names
from furuta_model import parameter_names

from .config import PRESETS, ScenarioError, make_scenario
from .registry import BUILTIN_NAMES, SMC_NAMES, ControllerSpecError

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_DIVERGED = 0, 1, 2, 3

DEFAULT_FMU = Path("build") / "FurutaPendulum.fmu"


class UsageError(ValueError):
    """Bad command-line input."""


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2, and no abbreviated flags.

    (``--controller`` would otherwise be taken for ``--controllers`` or
    ``--controller-param`` where it does not exist.)
    """

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def _plant_assignment(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    if name not in parameter_names():
        raise argparse.ArgumentTypeError(
            f"unknown plant parameter {name!r}; known: {', '.join(parameter_names())}")
    try:
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name}: {value!r} is not a number") from None


_CONTROLLER_FORMS = f"{', '.join(BUILTIN_NAMES)}, PATH.py:ClassName or package.module:ClassName"
HELP = "help"


def _controller_param(text: str) -> tuple[str, str]:
    if text.strip() == HELP:
        return HELP, ""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE (or 'help'), got {text!r}")
    return name.strip(), value.strip()


def _add_controller_param_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller-param", type=_controller_param, action="append", default=[],
                   metavar="NAME=VALUE",
                   help="a parameter of the controller (repeatable); "
                        "'--controller-param help' lists them with defaults and units")


def _add_scenario_flags(p: argparse.ArgumentParser, with_controller: bool) -> None:
    p.add_argument("--preset", choices=sorted(PRESETS), default="demo",
                   help="base scenario (default: demo); explicit flags override it")
    if with_controller:
        p.add_argument("--controller", default=None, metavar="NAME",
                       help=f"controller: {_CONTROLLER_FORMS} (default: smc-ann)")
    _add_controller_param_flag(p)
    for name, unit in (("theta1-0", "rad"), ("theta2-0", "rad"), ("omega1-0", "rad/s"),
                       ("omega2-0", "rad/s"), ("theta1-ref", "rad")):
        p.add_argument(f"--{name}", type=float, metavar="X", help=f"[{unit}]")
    p.add_argument("--param-error", type=float, metavar="E",
                   help="relative error of the controller's m2 l1 l2 I1 I2 (paper: 0.15)")
    for name in gain_names():
        p.add_argument(f"--{name.replace('_', '-')}", type=float, metavar="X")
    p.add_argument("--t-end", type=float, metavar="S", help="final time [s]")
    p.add_argument("--step", type=float, metavar="H",
                   help="communication step = controller period [s] (default 0.01)")
    p.add_argument("--plant", type=_plant_assignment, action="append", default=[],
                   metavar="NAME=VALUE", help=f"plant parameter ({', '.join(parameter_names())})")
    p.add_argument("--fmu", type=Path, default=DEFAULT_FMU, help=f"plant FMU (default {DEFAULT_FMU})")
    p.add_argument("--backend", choices=("fmu", "python"), default="fmu",
                   help="fmu: the FMU through fmpy; python: the same slave in-process")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand; with ``command``, ``sweep`` and ``report`` get
    their flags only if they are that command.

    Their flags need their modules (numpy, the sweep planner), which ``run``
    must not pay for at start-up; ``--help`` still lists them.
    """
    parser = _Parser(prog="python -m cosim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, required=True)
    run = sub.add_parser("run", help="one closed-loop run to CSV")
    _add_scenario_flags(run, with_controller=True)
    run.add_argument("--system", type=Path, default=None, metavar="SSP",
                     help="run this SSP system of FMUs (plant + controller FMU) instead; "
                          "its scenario comes from the file")
    run.add_argument("--coupling", choices=("gauss-seidel", "jacobi"), default="gauss-seidel",
                     help="with --system: exchange order (jacobi reproduces libcosim)")
    run.add_argument("--out", type=Path, default=None,
                     help="CSV path (default results/<controller>.csv)")
    run.add_argument("--interface", choices=("co-simulation", "model-exchange"),
                     default="co-simulation",
                     help="model-exchange: integrate the FMI 3.0 plant's Model Exchange "
                          "interface in the master with CVode (torque held over each step)")
    run.add_argument("--rtol", type=float, default=None, metavar="R",
                     help="with --interface model-exchange: CVode's relative tolerance "
                          "(default 1e-10)")
    cmp_ = sub.add_parser("compare", help="controllers on one scenario (default the three SMC "
                                          "variants): CSVs, plot, metrics")
    _add_scenario_flags(cmp_, with_controller=False)
    cmp_.add_argument("--controllers", type=_controller_list, default=SMC_NAMES,
                      metavar="LIST", help=f"comma-separated controllers ({_CONTROLLER_FORMS}; "
                                           f"default: {','.join(SMC_NAMES)})")
    cmp_.add_argument("--out-dir", type=Path, default=Path("results"),
                      help="folder of the CSVs and compare.png (default results)")
    _add_sweep_parser(sub, flags=command in (None, "sweep"))
    _add_report_parser(sub, flags=command in (None, "report"))
    _add_animate_parser(sub)
    return parser


def _from_spec(parse):
    """An argparse ``type`` that reports a SweepSpecError's message as is."""
    def convert(text):
        from .studies.sweep import SweepSpecError

        try:
            return parse(text)
        except SweepSpecError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return convert


def _controller_list(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(","))
    if not text.strip() or any(not n for n in names):
        raise argparse.ArgumentTypeError(f"empty name in {text!r}")
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"repeated controller in {text!r}")
    return names


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _float_list(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a list of numbers") from None


def _add_cluster_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=_count, default=None, metavar="N",
                   help="LocalCluster workers, one process each (default: the core count; "
                        "0: run in this process without Dask)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="use the existing Dask cluster at ADDRESS (tcp://host:port) instead")
    p.add_argument("--fmu", type=Path, default=DEFAULT_FMU, help=f"plant FMU (default {DEFAULT_FMU})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def _add_sweep_parser(sub, flags: bool = True) -> None:
    p = sub.add_parser("sweep", help="many runs on Dask: grid and Monte Carlo, one CSV row each")
    if not flags:
        return
    from .studies.sweep import parse_controllers

    # parsed with the controllers known (an axis may name a controller's parameter)
    p.add_argument("--grid", action="append", default=[],
                   metavar="NAME=START:STOP:COUNT|NAME=v1,v2,...",
                   help="a sweep axis (repeatable; the runs are the Cartesian product): a run "
                        "setting with underscores (theta2_0, lambda_u, ...), plant.NAME, "
                        "model_error.NAME, param_error_max with --monte-carlo, or a "
                        "parameter of the controllers")
    p.add_argument("--controllers", type=_from_spec(parse_controllers), default=None,
                   metavar="LIST", help=f"comma-separated controllers ({_CONTROLLER_FORMS}; "
                                        f"default: the three SMC variants)")
    _add_controller_param_flag(p)
    p.add_argument("--preset", choices=sorted(PRESETS), default="demo",
                   help="base scenario (default: demo)")
    p.add_argument("--monte-carlo", type=_count, default=0, metavar="N",
                   help="Monte Carlo samples per grid point (default 0: none)")
    p.add_argument("--param-error-max", type=float, default=None, metavar="E",
                   help="Monte Carlo bound: each of m2 l1 l2 I1 I2 of the controller's model "
                        "gets an error uniform in [-E, E] (default 0.15)")
    p.add_argument("--seed", type=_count, default=0, metavar="S",
                   help="seed of the Monte Carlo draws (default 0)")
    p.add_argument("--t-end", type=float, default=None, metavar="S", help="final time [s]")
    _add_cluster_flags(p)
    p.add_argument("--out", type=Path, default=Path("results") / "sweep.csv",
                   help="output CSV (default results/sweep.csv)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true",
                      help="keep the runs already in --out, run the others")
    mode.add_argument("--overwrite", action="store_true", help="replace an existing --out")


def _add_report_parser(sub, flags: bool = True) -> None:
    p = sub.add_parser("report", help="run the sweeps of the reproduction report and write it")
    if not flags:
        return
    from .studies.report import ReportConfig

    d = ReportConfig()
    p.add_argument("--out-dir", type=Path, default=Path("results"),
                   help="folder of report.md, its figures and sweeps/ (default results)")
    p.add_argument("--basin", type=_count, default=d.basin_points, metavar="N",
                   help=f"points per axis of the basin maps (default {d.basin_points})")
    p.add_argument("--mc-samples", type=_count, default=d.mc_samples, metavar="N",
                   help=f"Monte Carlo samples per error bound (default {d.mc_samples})")
    p.add_argument("--mc-bounds", type=_float_list, default=d.mc_bounds, metavar="E1,E2,...",
                   help="Monte Carlo error bounds (default "
                        f"{','.join(f'{e:g}' for e in d.mc_bounds)})")
    p.add_argument("--seed", type=_count, default=d.seed, metavar="S",
                   help=f"seed of the Monte Carlo draws (default {d.seed})")
    p.add_argument("--t-end", type=float, default=d.t_end, metavar="S",
                   help=f"final time of every run [s] (default {d.t_end:g})")
    p.add_argument("--resume", action="store_true",
                   help="keep the finished runs of sweep files of the same specification")
    _add_cluster_flags(p)


def _add_animate_parser(sub) -> None:
    p = sub.add_parser("animate", help="logged runs as a 3D animation side by side (GIF/MP4)")
    p.add_argument("runs", type=Path, nargs="+", metavar="RUN.csv", help="run CSVs")
    p.add_argument("--out", type=Path, required=True, metavar="FILE",
                   help="FILE.gif, or FILE.mp4 where ffmpeg is installed")
    p.add_argument("--label", action="append", default=None, metavar="TEXT",
                   help="panel title, once per CSV in order (default: the CSV's "
                        "controller column, else its file name stem)")
    p.add_argument("--fps", type=int, default=25, help="frames per second (default 25)")
    p.add_argument("--speed", type=float, default=1.0, metavar="X",
                   help="simulated seconds per second of animation (default 1: real time)")
    p.add_argument("--size", default=None, metavar="WxH",
                   help="image size [px] (default 300 x 320 per run)")
    p.add_argument("--plant", type=_plant_assignment, action="append", default=[],
                   metavar="NAME=VALUE",
                   help="plant parameter; l1 and l2 set the drawn lengths (default the paper's)")


def _sweep_errors(command):
    """``command`` with the sweep's errors turned into exit statuses (2 and 1)."""
    def guarded(args: argparse.Namespace) -> int:
        from .studies.sweep import SweepError, SweepSpecError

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
    from .results import check_writable
    from .studies.sweep import SweepSpecError, build_spec, open_executor, plan_runs, \
        read_finished, run_sweep

    spec = build_spec(args.grid, args.controllers, _controller_params(args), preset=args.preset,
                      monte_carlo=args.monte_carlo, param_error_max=args.param_error_max,
                      seed=args.seed, t_end=args.t_end)
    # Everything that can be refused is checked before a cluster is started.
    runs = plan_runs(spec)
    if not args.fmu.is_file():
        raise UsageError(f"FMU not found: {args.fmu} (build it with 'make fmu')")
    check_writable(args.out)
    workers = args.workers
    if args.out.is_file() and args.out.stat().st_size > 0:
        if args.resume:
            if len(read_finished(args.out, spec, runs)) == len(runs):
                workers = 0  # nothing left to run: no cluster
        elif not args.overwrite:
            raise SweepSpecError(f"{args.out} exists: pass --resume to continue it or "
                                 f"--overwrite to replace it")
    with open_executor(workers, None if workers == 0 else args.scheduler) as executor:
        print(f"sweep: {spec.n_runs} runs ({spec.n_points} grid points x {spec.n_samples} "
              f"samples x {len(spec.controllers)} controllers) {executor.description}",
              file=sys.stderr)
        summary = run_sweep(spec, args.out, args.fmu, executor, resume=args.resume,
                            overwrite=args.overwrite, progress=not args.no_progress)
    rate = summary.done / summary.wall_time if summary.wall_time > 0 else float("nan")
    print(f"wrote {summary.skipped + summary.done} of {summary.total} runs to {summary.path} "
          f"({summary.skipped} kept, {summary.done} run in {summary.wall_time:.1f} s, "
          f"{rate:.1f} runs/s; stabilized {summary.stabilized} of {summary.done})")
    if summary.failed:
        index, message = summary.failed[0]
        print(f"error: {len(summary.failed)} runs failed (first: run {index}: {message}); "
              f"--resume runs them again", file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK


@_sweep_errors
def _report_command(args: argparse.Namespace) -> int:
    from .studies.report import ReportConfig, build_report, check_config

    config = ReportConfig(basin_points=args.basin, mc_samples=args.mc_samples,
                          mc_bounds=args.mc_bounds, seed=args.seed, t_end=args.t_end)
    check_config(config)
    if not args.fmu.is_file():
        raise UsageError(f"FMU not found: {args.fmu} (build it with 'make fmu')")
    path = build_report(config, args.out_dir, args.fmu, workers=args.workers,
                        scheduler=args.scheduler, resume=args.resume,
                        progress=not args.no_progress)
    print(f"wrote {path}")
    return EXIT_OK


def scenario_from_args(args: argparse.Namespace):
    """The Scenario of parsed arguments (preset, then explicit flags)."""
    overrides = {k: getattr(args, k, None) for k in
                 ("controller", "theta1_0", "theta2_0", "omega1_0", "omega2_0", "theta1_ref",
                  "param_error", *gain_names(), "t_end", "step")}
    # compare hands its controllers their parameters itself (each takes its own)
    params = _controller_params(args) if args.command == "run" else None
    return make_scenario(args.preset, plant=dict(args.plant), controller_params=params,
                         **overrides)


def _controller_params(args: argparse.Namespace) -> dict:
    params = {}
    for name, value in args.controller_param:
        if name in params:
            raise UsageError(f"--controller-param {name} is given twice")
        params[name] = value
    return params


def _controllers_of(args: argparse.Namespace) -> tuple[str, ...]:
    if args.command == "run":
        return (args.controller or "smc-ann",)
    return tuple(args.controllers or SMC_NAMES)


def _parameter_help(args: argparse.Namespace) -> int:
    """``--controller-param help``: the parameters of each controller, on stdout."""
    from .registry import canonical_name, parameter_help

    print("\n\n".join(parameter_help(canonical_name(c)) for c in _controllers_of(args)))
    return EXIT_OK


def _system_command(args: argparse.Namespace) -> int:
    """``run --system SSP``: the system's own scenario, the project's master."""
    from .loop import COLUMNS
    from .results import check_writable, write_rows
    from .runner import EXIT_DIVERGED, report_divergence
    from .system import SystemFileError, run_ssp

    given = [k for k in ("controller", "theta1_0", "theta2_0", "omega1_0", "omega2_0",
                         "theta1_ref", "param_error", *gain_names(), "t_end", "step")
             if getattr(args, k, None) is not None] + (["plant"] if args.plant else []) \
        + (["controller_param"] if args.controller_param else [])
    given += [k for k, default in (("backend", "fmu"), ("fmu", DEFAULT_FMU),
                                   ("interface", "co-simulation"), ("rtol", None))
              if getattr(args, k) != default]
    if given:
        raise UsageError(f"--system takes its scenario from the system file; "
                         f"--{given[0].replace('_', '-')} does not apply")
    if not args.system.is_file():
        raise UsageError(f"system file not found: {args.system}")
    out = check_writable(args.out or Path("results") / f"{args.system.stem}.csv")
    try:
        result = run_ssp(args.system, args.coupling)
    except SystemFileError as exc:
        raise UsageError(str(exc)) from exc
    write_rows(result.rows, COLUMNS, out)
    if result.diverged:
        report_divergence(result)
        return EXIT_DIVERGED
    return EXIT_OK


def _plant_options(args: argparse.Namespace) -> dict:
    """``interface`` and ``rtol`` of ``run``, checked against the backend and the FMU."""
    from .fmu import fmi_version

    if args.interface == "co-simulation":
        if args.rtol is not None:
            raise UsageError("--rtol applies to --interface model-exchange only")
        return {}
    if args.backend != "fmu":
        raise UsageError("--interface model-exchange needs --backend fmu")
    version = fmi_version(args.fmu)
    if not version.startswith("3."):
        raise UsageError(f"--interface model-exchange needs an FMI 3.0 FMU "
                         f"(build/fmi3/FurutaPendulum.fmu); {args.fmu} is FMI {version}")
    if args.rtol is not None and not (0.0 < args.rtol < 1.0):
        raise UsageError(f"--rtol must be in (0, 1), got {args.rtol!r}")
    options = {"interface": "model-exchange"}
    if args.rtol is not None:
        options["rtol"] = args.rtol
    return options


def _animate_command(args: argparse.Namespace) -> int:
    from .studies.animate import command

    return command(args)


def main(argv: list[str] | None = None) -> int:
    # Only what every command needs is imported here; sweep, report and run
    # --system import their own modules and turn their errors into exit
    # statuses, so that ``run`` starts fast.
    from .plant import PlantError
    from .results import ResultFileError

    from .registry import ControllerFailure

    argv = sys.argv[1:] if argv is None else list(argv)
    # The first word that is not an option is the subcommand (the top level has
    # no option that takes a value).
    command = next((a for a in argv if not a.startswith("-")), None)
    try:
        args = build_parser(command).parse_args(argv)
        if any(name == HELP for name, _ in getattr(args, "controller_param", [])):
            return _parameter_help(args)
        if args.command == "sweep":
            return _sweep_command(args)
        if args.command == "report":
            return _report_command(args)
        if args.command == "animate":
            return _animate_command(args)
        if args.command == "run" and args.system is not None:
            return _system_command(args)
        scenario = scenario_from_args(args)
        if args.backend == "fmu" and not args.fmu.is_file():
            raise UsageError(f"FMU not found: {args.fmu} (build it with 'make fmu')")
        if args.command == "run":
            from .runner import run_to_csv
            from .registry import label
            out = args.out or Path("results") / f"{label(scenario.controller_name)}.csv"
            return run_to_csv(scenario, out, backend=args.backend, fmu=args.fmu,
                              **_plant_options(args))
        from .studies.compare import compare
        return compare(scenario, args.out_dir, backend=args.backend, fmu=args.fmu,
                       controllers=args.controllers, controller_params=_controller_params(args))
    except (UsageError, ScenarioError, ResultFileError, ControllerSpecError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (PlantError, ControllerFailure) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
