"""Mutation testing of the physics and decision code with mutmut 3 (``make mutate``).

What is mutated (:data:`TARGETS`): the model package ``furuta_model``, the
FMI framework of the slaves (``furuta_fmi``: lifecycle, refusals, access
checks), the model folders (``furuta_fmus``: the tables and what each FMU's
calls do), ``controllers/``, the master core and the Gauss-Seidel master
(``cosim/run_rules.py``, ``cosim/loop.py``), the system master
(``cosim/system/simulation.py``), the metrics (``cosim/studies/metrics.py``)
and the FMU and plant drivers (``cosim/fmu/``, ``cosim/plant/``).

A test that depends on a per-process cache (``cosim.fmu``'s model
descriptions, extracted folders) must empty it first: mutmut runs each
mutant's tests in a fork of a process that has run the whole selection once.

Which tests run against each mutant: those of :data:`TESTS` that execute the
mutated function (mutmut records that in one run of the unmutated code), in
this process.  Why in this process only: a pythonfmu FMU embeds its *own*
renamed copy of the model and the slave (``furuta_model_<digest>``, see the
README), so a mutant of ``fmu_src/embedded`` is seen by the code that runs in
the test's process from the working tree (the ``python`` backend, the
model's and the controller's tests, the in-process slaves), never by a built
FMU unless the FMU were rebuilt for each mutant (about 10 s each, for
thousands of mutants).  Tests that start a command line or a checker in a
subprocess import the unmutated tree and are left out.  The built FMUs still
take part: a mutant of the model must make the in-process code disagree with
the FMU's unmutated copy or with the tests' independent oracles.

mutmut names a mutant by its module, and the embedded modules are top-level
modules (``furuta_model``, not ``fmu_src.embedded.furuta_model``), so the run
is made in a staging copy of the tree, ``build/mutation/`` (:func:`stage`):
every file of the checkout at its own path (the tests read the docs, the
examples, the model folders' data), the built FMUs, and every installed
package once more under ``src/`` in its import-name layout, read from
pyproject's ``[tool.setuptools]`` (mutmut mutates ``src/`` and puts it first
on ``sys.path``).  Nothing of it is a list kept here: a new file, folder or
package is staged as it is checked in.  ``tests/packaging/test_mutate.py``
runs tests of the selection in a stage, unmutated, so a stage that lacks what
the tests read fails ``make test``, not only ``make mutate``.

Output: killed / survived / timeout / other per module on stdout, the
survivors (name and diff) in ``build/mutation/survivors.txt``; survivors
listed with a reason in ``tests/mutation_equivalents.txt`` (mutants that
change nothing observable) are counted apart, the others are the gaps.
A table by package follows (:func:`package_table`). Exit status 0 when in every
package at least :data:`GOAL` of the mutants are detected (killed, or timed out: a
mutant that makes the tests hang is caught) or listed as equivalent, and every
survivor is explained; 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STAGE = ROOT / "build" / "mutation"
EQUIVALENTS = ROOT / "tests" / "mutation_equivalents.txt"
VERDICTS = STAGE / "verdicts.json"
GOAL = 0.95

#: Files mutated (in the staging tree's src/) and the mutant-name patterns run.
ONLY_MUTATE = [
    "src/furuta_model/*.py",
    "src/furuta_fmi/*.py",
    "src/furuta_fmus/*/*.py",
    "src/controllers/*.py",
    "src/cosim/loop.py",
    "src/cosim/run_rules.py",
    "src/cosim/system/simulation.py",
    "src/cosim/studies/metrics.py",
    "src/cosim/fmu/*.py",
    "src/cosim/plant/*.py",
]
TARGETS = [
    "furuta_model.*",
    "furuta_fmi.*",
    "furuta_fmus.*",
    "controllers.*",
    "cosim.loop.*",
    "cosim.run_rules.*",
    "cosim.system.simulation.*",
    "cosim.studies.metrics.*",
    "cosim.fmu.*",
    "cosim.plant.*",
]

#: The tests run against the mutants: those that run the working tree's code here.
#: Left out for time, as the functions they run are covered by these: the command
#: line's flag replay (tests/cosim/test_cli_flags.py, 35 closed loops through cli.main),
#: the FMI 3.0 plant's own tests (tests/framework/test_fmi3.py; its driver is checked by
#: tests/cosim/test_fmu.py) and the property test of the FMU's boundary
#: (tests/framework/test_fmi2.py::test_fmu_boundary, 150 random runs through the FMU).
TESTS = [
    "tests/models/test_dynamics.py",
    "tests/controllers/test_controllers.py",
    "tests/controllers/test_plugins.py",
    "tests/controllers/test_protocol.py",
    "tests/controllers/test_lqr.py",
    "tests/models/test_contracts.py",
    "tests/cosim/test_closed_loop_golden.py",
    "tests/cosim/test_divergence.py",
    "tests/framework/test_fmi2.py",
    "tests/cosim/test_fmu.py",
    "tests/packaging/test_fmi3_refusals.py",
    "tests/framework/test_slaves_in_process.py",
    "tests/framework/test_fmi3_slave_in_process.py",
    "tests/framework/test_refusal_rules.py",
    "tests/models/test_references.py",
    "tests/studies/test_metrics.py",
    "tests/cosim/test_system.py",
    "tests/framework/test_reference_counts.py",
    # the Model Exchange plant driver, the sensor in the loop and the swing-up
    # controller, whose in-process tests these are (no other selected test runs them)
    "tests/cosim/test_model_exchange.py",
    "tests/cosim/test_sensor.py",
    "tests/controllers/test_swingup.py",
    "tests/controllers/test_law.py",
    "tests/models/test_model_variables.py",
    "tests/framework/test_variables.py",
    # the slaves' hook contract (furuta_fmi.slave) and the grid's time rule
    "tests/framework/test_hook_contract.py",
    "tests/models/test_grid.py",
    # A step of 5000 s, the largest accepted: a million RK4 steps in this process
    # and in the FMU, 40 s, for each of the hundreds of mutants of the step's path.
    # tests/framework/test_refusal_rules.py checks that boundary of the rule itself.
    "--deselect",
    "tests/framework/test_slaves_in_process.py::test_plant_refuses_or_discards_steps_like_the_fmu[0.0-5000.0-0.0]",
    "--deselect",
    "tests/framework/test_fmi2.py::test_fmu_boundary",
    # These start a subprocess (the command line, a checker), which imports the
    # unmutated tree: they cannot see a mutant.
    "--deselect",
    "tests/framework/test_fmi2.py::test_host_survives_many_refusals",
    "--deselect",
    "tests/cosim/test_system.py::test_controller_fmu_passes_both_checkers",
    "--deselect",
    "tests/cosim/test_system.py::test_cli_runs_the_system",
    "--deselect",
    "tests/cosim/test_system.py::test_corrupt_ssp_is_a_one_line_error",
    "--deselect",
    "tests/framework/test_reference_counts.py::test_instances_leave_the_slave_module_its_references",
    "--deselect",
    "tests/framework/test_fmi2.py::test_wrong_value_references_are_refused_not_fatal",
]

#: mutmut's exit codes of a mutant's test run (mutmut.stats.status_by_exit_code); a
#: test process that crashed (SIGSEGV, SIGKILL: mutmut's "segfault") failed its tests,
#: so that mutant counts as killed.
STATUS = {
    0: "survived",
    1: "killed",
    3: "killed",
    2: "interrupted",
    5: "no tests",
    33: "no tests",
    34: "skipped",
    35: "suspicious",
    36: "timeout",
    -24: "timeout",
    24: "timeout",
    152: "timeout",
    255: "timeout",
    -11: "killed",
    -9: "killed",
    37: "caught by type check",
}


def _toml_list(values) -> str:
    return "[" + ", ".join(json.dumps(v) for v in values) + "]"


def project_files(root: Path = ROOT) -> list[str]:
    """The checkout's files as git sees them: tracked, or new and not ignored (their
    working-tree content), relative to ``root``; no build output, caches or venv."""
    done = subprocess.run(
        ["git", "-C", str(root), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        check=True,
        capture_output=True,
        text=True,
    )
    return sorted(f for f in set(done.stdout.split("\0")) if f and (root / f).is_file())


def package_dirs(root: Path = ROOT) -> dict[str, str]:
    """Every installed package and module: its import name (``furuta_fmi.native``,
    ``furuta_pendulum_slave``) -> its path in the checkout.  setuptools reads
    pyproject's ``[tool.setuptools]`` (a list or a find directive alike); the path is
    setuptools' rule, the longest ``package-dir`` prefix of the name."""
    from setuptools.config.pyprojecttoml import apply_configuration
    from setuptools.dist import Distribution

    dist = apply_configuration(Distribution(), str(root / "pyproject.toml"))
    mapping = dist.package_dir or {}

    def where(name: str) -> str:
        parts = name.split(".")
        for n in range(len(parts), -1, -1):
            prefix = ".".join(parts[:n])
            if prefix in mapping:
                return "/".join(p for p in [mapping[prefix].rstrip("/"), *parts[n:]] if p)
        return "/".join(parts)

    out = {name: where(name) for name in dist.packages or []}
    out.update({name: where(name) + ".py" for name in dist.py_modules or []})
    return out


def staged_path(path: str, packages: dict[str, str]) -> str | None:
    """Where a checkout file goes under the stage's ``src/``: the file's deepest package
    in import-name layout (``fmu_src/embedded/furuta_fmi/lifecycle.py`` ->
    ``furuta_fmi/lifecycle.py``), or None for a file of no package."""
    best = None
    for name, where in packages.items():
        if where.endswith(".py"):
            if path == where:
                return name + ".py"
        elif path.startswith(where + "/") and (best is None or len(where) > len(packages[best])):
            best = name
    if best is None:
        return None
    return best.replace(".", "/") + "/" + path[len(packages[best]) + 1 :]


def stage(dest: Path | None = None, root: Path = ROOT, build: Path | None = None) -> None:
    """The tree as mutmut needs it in ``dest``: every file of the checkout
    (:func:`project_files`) at its own path, because the tests read files of the tree
    (docs, examples, the model folders' data, the golden results), the built FMUs of
    ``build`` (default ``root/build``) in ``build/``, and the installed packages once
    more under ``src/`` in their import-name layout (:func:`package_dirs`), which
    mutmut mutates and puts first on ``sys.path``."""
    dest = dest or STAGE
    if dest.exists():
        shutil.rmtree(dest)  # verdicts.json and the logs of earlier runs go too
    dest.mkdir(parents=True)
    packages = package_dirs(root)
    files = project_files(root)
    for path in files:
        staged = staged_path(path, packages)
        for target in (path, staged and "src/" + staged):
            if target:
                (dest / target).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(root / path, dest / target)
    built = build or root / "build"
    (dest / "build").mkdir()
    for item in built.iterdir():
        # no stage (this one or another) and no cross-check bundle: the tests use neither
        if item.name.startswith(("mutation", "cross-check")) or item.resolve() == dest.resolve():
            continue
        (shutil.copytree if item.is_dir() else shutil.copy2)(item, dest / "build" / item.name)
    # cosim.data finds the built FMUs beside the packages in a clone (PROJECT_BUILD, where a
    # pyproject.toml is): so beside src/'s too
    (dest / "src" / "build").symlink_to(Path("..") / "build", target_is_directory=True)
    (dest / "src" / "pyproject.toml").symlink_to(Path("..") / "pyproject.toml")
    # the build finds the model folders beside its own package (fmu_src/embedded/, read
    # as files, not imported): so beside src/fmu_src's too, as a copy (mutmut's copy of
    # src/ into mutants/ does not follow a symlinked folder); never imported from there,
    # its Python files are not mutated
    embedded = dest / "src" / "fmu_src" / "embedded"
    if not embedded.exists() and (dest / "fmu_src" / "embedded").is_dir():
        shutil.copytree(dest / "fmu_src" / "embedded", embedded)
    write_config(dest, also_copy=["build", "src/build", *top_level(files)])


def top_level(files: list[str]) -> list[str]:
    """The checkout's top-level files and folders, which mutmut copies beside its mutants
    (its own pyproject.toml it writes itself)."""
    return sorted({path.split("/")[0] for path in files} - {"pyproject.toml"})


def refresh_tests() -> None:
    """The working tree's tests (and test selection) into an existing stage, results kept."""
    for target in (STAGE / "tests", STAGE / "mutants" / "tests"):
        shutil.copytree(
            ROOT / "tests", target, dirs_exist_ok=True, ignore=shutil.ignore_patterns("__pycache__")
        )
    write_config(STAGE, also_copy=["build", "src/build", *top_level(project_files())])


def also_copied(dest: Path) -> list[str]:
    """The stage's ``also_copy`` (what mutmut copies beside its mutants besides src/)."""
    import tomllib

    return tomllib.loads((dest / "pyproject.toml").read_text())["tool"]["mutmut"]["also_copy"]


def write_config(dest: Path, also_copy: list[str]) -> None:
    """The checkout's pyproject (the tests read it) with mutmut's settings added."""
    (dest / "pyproject.toml").write_text(
        (ROOT / "pyproject.toml").read_text()
        + f"""
[tool.mutmut]
source_paths = ["src"]
only_mutate = {_toml_list(ONLY_MUTATE)}
also_copy = {_toml_list(also_copy)}
pytest_add_cli_args_test_selection = {_toml_list(selection())}
"""
    )


def selection(args: list[str] = TESTS) -> list[str]:
    """The test selection, checked: a file of it (or of a deselection) that is not
    there is an error, never a test silently left out."""
    missing = [
        a.split("::")[0]
        for a in args
        if a.startswith("tests/") and not (ROOT / a.split("::")[0]).is_file()
    ]
    if missing:
        raise SystemExit(
            f"tools/mutate.py: TESTS names test files that do not exist: "
            f"{', '.join(sorted(set(missing)))}"
        )
    return list(args)


def module_of(name: str) -> str:
    """``furuta_model.dynamics`` of ``furuta_model.dynamics.x_accelerations__mutmut_3``."""
    parts = name.split(".")
    for i, part in enumerate(parts):
        if part.startswith("x_") or part.startswith("x\u01c1"):
            return ".".join(parts[:i])
    return name.rsplit(".", 1)[0]


#: mutmut's status marks in its "Mutant results" listing (mutmut.stats.emoji_by_status).
EMOJI = {
    "\U0001f389": "killed",
    "\U0001f4a5": "killed",
    "\U0001f641": "survived",
    "\u23f0": "timeout",
    "\U0001fae5": "no tests",
    "\U0001f914": "suspicious",
    "\U0001f507": "skipped",
    "\U0001f9d9": "caught by type check",
    "\U0001f6d1": "interrupted",
}


def results(stage: Path | None = None) -> dict[str, str]:
    """Status of every mutant, by name: the latest verdict of any run in build/mutation/.

    mutmut's .meta files hold the verdicts of the last run only (a run with another
    test selection clears the others), so the "Mutant results" listings that each
    run leaves in mutmut.log are read first, in order, and the .meta files last;
    a mutant not checked by a later run keeps its earlier verdict.
    """
    import fnmatch

    stage = stage or STAGE
    verdicts = stage / "verdicts.json"
    out: dict[str, str] = {}
    if verdicts.is_file():  # the merged verdicts of the runs before the last rerun
        out.update(json.loads(verdicts.read_text()))
    log = stage / "mutmut.log"
    if log.is_file():
        listing = False
        for line in log.read_text(errors="replace").replace("\r", "\n").splitlines():
            if line.startswith("Mutant results"):
                listing = True
                continue
            if line.startswith("Running mutation testing"):
                listing = False
            mark, _, name = line.partition(" ")
            if listing and name and "__mutmut_" in name:
                if mark in EMOJI:
                    out[name.strip()] = EMOJI[mark]
                elif out.get(name.strip()) in (None, "not run"):
                    out[name.strip()] = "not run"
    for meta in (stage / "mutants").rglob("*.meta"):
        data = json.loads(meta.read_text())
        for name, code in data.get("exit_code_by_key", {}).items():
            if code is not None:
                out[name] = STATUS.get(code, "suspicious")
            elif out.get(name) in (None, "not run"):
                out[name] = "not run"
    return {k: v for k, v in out.items() if any(fnmatch.fnmatch(k, p) for p in TARGETS)}


def function_of(name: str) -> str:
    """The mutated function of the mutant ``name`` (its name without ``__mutmut_N``)."""
    return name.rsplit("__mutmut_", 1)[0]


def function_hashes(stage: Path) -> dict[str, str]:
    """mutmut's hash of each mutated function's code in ``stage``, by ``module.function``."""
    out = {}
    root = stage / "mutants" / "src"
    for meta in root.rglob("*.py.meta"):
        module = ".".join(meta.relative_to(root).with_suffix("").with_suffix("").parts)
        module = module.removesuffix(".__init__")
        for function, digest in (
            json.loads(meta.read_text()).get("hash_by_function_name", {}).items()
        ):
            out[f"{module}.{function}"] = digest
    return out


def merged(status: dict[str, str], later: dict[str, str], changed=frozenset()) -> dict[str, str]:
    """``status`` with the verdicts of ``later`` (another stage's, of a run on a newer
    tree and newer tests) where it has one; the mutants of a function whose code
    ``changed`` between the stages are made from the code, so they are the later
    stage's only (that stage must run all of them)."""
    out = {k: v for k, v in status.items() if function_of(k) not in changed}
    out.update({k: v for k, v in later.items() if v != "not run" or function_of(k) in changed})
    return out


def equivalents() -> dict[str, str]:
    """Committed survivors that change nothing observable: name -> reason."""
    out = {}
    if EQUIVALENTS.is_file():
        for line in EQUIVALENTS.read_text().splitlines():
            line = line.strip()
            if line and not line.startswith("#"):
                name, _, reason = line.partition(" ")
                out[name] = reason.strip()
    return out


#: The columns of the table by package (:func:`package_table`).
PACKAGE_COLUMNS = ("killed", "timeout", "listed", "survived", "no tests", "not run", "other")


def package_table(status: dict[str, str], known: dict[str, str]) -> dict[str, dict]:
    """Counts of :data:`PACKAGE_COLUMNS` by package (the first part of a mutant's module:
    ``controllers``, ``cosim``, ``furuta_fmi``, ...): a survivor listed in
    ``tests/mutation_equivalents.txt`` counts as *listed*, not *survived*."""
    out = {}
    for name, st in sorted(status.items()):
        counts = out.setdefault(module_of(name).split(".")[0], dict.fromkeys(PACKAGE_COLUMNS, 0))
        if st not in ("killed", "timeout") and name in known:
            st = "listed"
        counts[st if st in counts else "other"] += 1
    return out


# The diffs of many mutants in one process of the stage (``mutmut show`` per mutant starts
# an interpreter and reads every .meta file each time: minutes for a thousand survivors).
_SHOW_ALL = r"""
import json, sys
from pathlib import Path
from mutmut.mutation.diff_apply import get_diff_for_mutant
names = json.loads(sys.stdin.read())
paths = {}
for meta in Path("mutants").rglob("*.py.meta"):
    for k in json.loads(meta.read_text()).get("exit_code_by_key", {}):
        paths[k] = Path(str(meta.relative_to("mutants"))[: -len(".meta")])
out = {}
for n in names:
    try:
        out[n] = get_diff_for_mutant(n, path=paths[n])
    except Exception as exc:
        out[n] = f"(no diff: {exc!r})"
print(json.dumps(out))
"""


def show(names: list[str], stage: Path | None = None) -> dict[str, str]:
    """The diff of each mutant of ``names`` (mutmut's own, as ``mutmut show`` prints it)."""
    if not names:
        return {}
    p = subprocess.run(
        [sys.executable, "-c", _SHOW_ALL],
        input=json.dumps(names),
        cwd=stage or STAGE,
        capture_output=True,
        text=True,
    )
    if p.returncode != 0:
        return dict.fromkeys(names, p.stderr.strip()[-500:])
    return json.loads(p.stdout)


def main(argv=None) -> int:
    global STAGE, VERDICTS
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-children", type=int, default=os.cpu_count() or 2)
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="summarise the last run in build/mutation/ without running",
    )
    parser.add_argument(
        "--rerun-survivors",
        action="store_true",
        help="keep the last run, take the working tree's tests and run the "
        "mutants it did not kill again",
    )
    parser.add_argument(
        "--stage",
        type=Path,
        default=STAGE,
        help="the staging folder (default build/mutation); another one runs "
        "beside a run in progress",
    )
    parser.add_argument(
        "--merge",
        type=Path,
        action="append",
        default=[],
        metavar="STAGE",
        help="with --report-only: the verdicts of another stage (run later, on a newer "
        "tree) replace this one's where it has them, and all of a function whose code "
        "changed (mutmut's hashes) where it ran that function; repeatable, later wins",
    )
    parser.add_argument(
        "patterns",
        nargs="*",
        help="mutant-name patterns (default: all targets; with --rerun-survivors: of the "
        "survivors to run again)",
    )
    args = parser.parse_args(argv)
    STAGE, VERDICTS = args.stage.resolve(), args.stage.resolve() / "verdicts.json"
    start = time.monotonic()
    if args.rerun_survivors:
        import fnmatch

        before = results()
        survivors = [
            k
            for k, v in before.items()
            if v not in ("killed", "timeout")
            and (not args.patterns or any(fnmatch.fnmatch(k, p) for p in args.patterns))
        ]
        # mutmut clears its verdicts when the tests change: keep them, and start a new log.
        VERDICTS.write_text(json.dumps(before, indent=0, sort_keys=True))
        (STAGE / "mutmut.log").rename(STAGE / f"mutmut-{int(time.time())}.log")
        refresh_tests()
        args.patterns = survivors
        print(f"running {len(survivors)} mutants not killed before again", file=sys.stderr)
    elif not args.report_only:
        stage()
    if not args.report_only:
        env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
        env.pop("CI", None)
        cmd = [
            sys.executable,
            "-m",
            "mutmut",
            "run",
            "--max-children",
            str(args.max_children),
            *(args.patterns or TARGETS),
        ]
        with open(STAGE / "mutmut.log", "w") as log:
            # mutmut's own exit status is not its verdict (and pythonfmu can
            # abort the process at exit after the results are written): the
            # verdict is read from the .meta files below.
            subprocess.run(cmd, cwd=STAGE, env=env, stdout=log, stderr=subprocess.STDOUT)
    status = results()
    where = dict.fromkeys(status, STAGE)
    first, renewed = function_hashes(STAGE), set()
    for other in args.merge:
        later = results(other.resolve())
        ran = {function_of(k) for k, v in later.items() if v != "not run"}
        changed = {
            f
            for f, digest in function_hashes(other.resolve()).items()
            if first.get(f, digest) != digest and f in ran
        }
        status = merged(status, later, changed)
        renewed |= changed
        where.update({k: other.resolve() for k, v in later.items() if v != "not run"})
    stale = sorted(
        {
            f
            for other in args.merge
            for f, digest in function_hashes(other.resolve()).items()
            if first.get(f, digest) != digest
        }
        - renewed
    )
    if stale:
        raise SystemExit(
            f"--merge: functions changed since {STAGE} that no merged stage ran: {', '.join(stale)}"
        )
    if args.patterns and not args.rerun_survivors:  # a subset: its mutants only
        import fnmatch

        status = {
            k: v for k, v in status.items() if any(fnmatch.fnmatch(k, p) for p in args.patterns)
        }
    if not status:
        print(
            f"no mutant results in {STAGE / 'mutants'}: see {STAGE / 'mutmut.log'}", file=sys.stderr
        )
        return 1
    known = equivalents()
    per_module = defaultdict(lambda: defaultdict(int))
    for name, st in status.items():
        per_module[module_of(name)][st] += 1
    columns = ["killed", "survived", "timeout", "no tests", "not run"]
    print(
        f"{'module':<28}" + "".join(f"{c:>10}" for c in columns) + f"{'other':>8}{'killed %':>10}"
    )
    total = defaultdict(int)
    for module in sorted(per_module):
        counts = per_module[module]
        other = sum(v for k, v in counts.items() if k not in columns)
        n = sum(counts.values())
        for k, v in counts.items():
            total[k] += v
        print(
            f"{module:<28}"
            + "".join(f"{counts.get(c, 0):>10}" for c in columns)
            + f"{other:>8}{100.0 * counts.get('killed', 0) / n:>9.1f}%"
        )
    n = sum(total.values())
    killed = total.get("killed", 0)
    survivors = sorted(k for k, v in status.items() if v not in ("killed", "timeout"))
    explained = [s for s in survivors if s in known]
    gaps = [s for s in survivors if s not in known]
    print(
        f"{'all':<28}"
        + "".join(f"{total.get(c, 0):>10}" for c in columns)
        + f"{sum(v for k, v in total.items() if k not in columns):>8}"
        + f"{100.0 * killed / n:>9.1f}%"
    )
    by_package = package_table(status, known)
    print()
    print(
        f"{'package':<14}"
        + "".join(f"{c:>9}" for c in PACKAGE_COLUMNS)
        + f"{'detected':>10}{'+ listed':>10}"
    )
    for package, counts in by_package.items():
        m = sum(counts.values())
        found = counts["killed"] + counts["timeout"]
        print(
            f"{package:<14}"
            + "".join(f"{counts[c]:>9}" for c in PACKAGE_COLUMNS)
            + f"{100.0 * found / m:>9.1f}%{100.0 * (found + counts['listed']) / m:>9.1f}%"
        )
    print()
    detected = killed + total.get("timeout", 0)
    print(
        f"{n} mutants: {killed} killed ({100.0 * killed / n:.1f} %), "
        f"{total.get('timeout', 0)} timeouts (a mutant that makes the tests hang is "
        f"detected: {100.0 * detected / n:.1f} % detected), {len(survivors)} not "
        f"detected, of which {len(explained)} listed as equivalent in "
        f"{EQUIVALENTS.relative_to(ROOT)} and {len(gaps)} unexplained; "
        f"detected or equivalent: {100.0 * (detected + len(explained)) / n:.1f} %"
    )
    report = STAGE / "survivors.txt"
    diffs = {}
    for stage_of in {where.get(name, STAGE) for name in survivors}:
        diffs.update(
            show(
                [
                    n
                    for n in survivors
                    if where.get(n, STAGE) == stage_of and status[n] in ("survived", "timeout")
                ],
                stage_of,
            )
        )
    with open(report, "w") as f:
        for name in survivors:
            tag = f"listed: {known[name]}" if name in known else status[name]
            f.write(f"=== {name} [{tag}]\n{diffs.get(name, '')}\n\n")
    print(f"survivors: {report}")
    if not args.report_only:
        print(f"time: {time.monotonic() - start:.0f} s")
    short = [
        package
        for package, counts in by_package.items()
        if (counts["killed"] + counts["timeout"] + counts["listed"]) / sum(counts.values()) < GOAL
    ]
    if short:
        print(f"below {100 * GOAL:.0f} % detected or listed: {', '.join(short)}")
    return 0 if not short and not gaps else 1


if __name__ == "__main__":
    sys.exit(main())
