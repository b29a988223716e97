"""``make mutate``'s stage (``tools/mutate.py``): the selected tests pass in it, unmutated.

mutmut runs the selection once on the unmutated code before any mutant; when a
test fails there (a file the tests read missing from the stage), no mutant runs
and the report says "0 killed".  ``make mutate`` is not part of ``make test``
(it takes long), so this file is its guard: it builds a stage as
:func:`mutate.stage` builds it, and runs tests of the selection in it the way
mutmut imports them (the stage's ``src/`` first on ``sys.path``), checking that
they pass and that the code they ran is the staged copy, not the checkout.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TIMEOUT = 600  # safety net [s]; a few seconds of tests, a few of collection

pytestmark = pytest.mark.slow


def _load_mutate():
    spec = importlib.util.spec_from_file_location("mutate_tool", ROOT / "tools" / "mutate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


mutate = _load_mutate()

# pytest inside the stage as mutmut imports the code: src/ first, then the stage's
# own files; neither the checkout nor the working directory on the path.  Prints
# where each named package was imported from.
_RUNNER = r"""
import json, os, sys
stage = os.getcwd()
sys.path[:] = [os.path.join(stage, "src"), stage] + [p for p in sys.path if p not in ("", stage)]
import pytest
code = pytest.main(sys.argv[2:])
print("MODULES " + json.dumps({n: getattr(sys.modules.get(n), "__file__", None)
                               for n in sys.argv[1].split(",")}))
sys.exit(code)
"""


def _pytest_in(stage: Path, *args: str) -> tuple[subprocess.CompletedProcess, dict]:
    names = sorted({name.split(".")[0] for name in mutate.package_dirs()})
    # CI=true: a test that skips in the stage (a file it needs not there) fails here
    done = subprocess.run(
        [sys.executable, "-c", _RUNNER, ",".join(names), *args],
        cwd=stage,
        env={**os.environ, "CI": "true"},
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    line = [x for x in done.stdout.splitlines() if x.startswith("MODULES ")]
    return done, json.loads(line[-1][len("MODULES ") :]) if line else {}


def _files_and_deselected(selection: list[str]) -> tuple[list[str], list[str]]:
    files, deselected = [], []
    args = iter(selection)
    for arg in args:
        (deselected.append(next(args)) if arg == "--deselect" else files.append(arg))
    return files, deselected


@pytest.fixture(scope="module")
def stage(tmp_path_factory) -> Path:
    dest = tmp_path_factory.mktemp("mutation") / "stage"
    mutate.stage(dest)
    return dest


@pytest.fixture(scope="module")
def collected(stage) -> list[str]:
    """The ids of the selection's files (without its deselections), collected in the stage."""
    files, _ = _files_and_deselected(mutate.selection())
    done, _ = _pytest_in(stage, "--collect-only", "-q", *files)
    assert done.returncode == 0, (
        f"the selection does not collect in the stage:\n{done.stdout[-3000:]}"
    )
    return [line for line in done.stdout.splitlines() if "::" in line]


def test_the_selection_names_existing_tests_and_every_deselection_takes_one(collected):
    files, deselected = _files_and_deselected(mutate.selection())
    assert files, "tools/mutate.py selects no test"
    for prefix in deselected:  # pytest ignores a --deselect that matches nothing
        assert any(i == prefix or i.startswith(prefix + "[") for i in collected), (
            f"tools/mutate.py deselects {prefix}, which is not a test of the selection"
        )


def test_the_stage_src_has_no_symlinked_folder(stage):
    """mutmut copies the stage's src/ into mutants/ file by file (os.walk, which does not
    follow a symlinked folder) and runs the tests there: a folder the tests need that is
    a symlink in src/ is missing in mutants/ (and no mutant runs)."""
    linked = [p for p in (stage / "src").rglob("*") if p.is_symlink() and p.is_dir()]
    also_copied = set(mutate.also_copied(stage))
    assert [p for p in linked if str(p.relative_to(stage)) not in also_copied] == []


def test_the_stage_runs_tests_of_every_selected_file_unmutated_from_its_src(stage, collected):
    files, deselected = _files_and_deselected(mutate.selection())
    # The first test of each selected file.
    chosen = {}
    for test_id in collected:
        if not any(test_id == d or test_id.startswith(d + "[") for d in deselected):
            chosen.setdefault(test_id.split("::")[0], test_id)
    assert set(chosen) == set(files), f"a selected file has no test: {set(files) - set(chosen)}"
    # and tests that once failed there: one reads the docs, one runs the CLI's default
    # plant (found beside the packages, cosim.data.PROJECT_BUILD)
    done, modules = _pytest_in(
        stage,
        "-q",
        *chosen.values(),
        "tests/cosim/test_closed_loop_golden.py",
        "tests/cosim/test_sensor.py::test_run_with_sensor_flags_writes_the_measured_columns",
    )
    assert done.returncode == 0, f"the unmutated run fails in the stage:\n{done.stdout[-4000:]}"
    imported = {n: f for n, f in modules.items() if f}
    assert {"cosim", "furuta_model", "controllers"} <= set(imported), imported
    for name, where in imported.items():
        assert Path(where).is_relative_to(stage / "src"), (
            f"{name} ran from {where}, not the stage's src/"
        )


def test_the_stage_reads_the_package_folders_from_pyproject(tmp_path):
    """A folder renamed in pyproject's package-dir (the import name kept) is staged by its
    import name: nothing in tools/mutate.py names a folder."""
    (tmp_path / "pyproject.toml").write_text("""[project]
name = "x"
version = "0"
[tool.setuptools]
packages = ["furuta_model", "furuta_fmi", "furuta_fmi.native", "furuta_fmus",
            "furuta_fmus.Oscillator", "cosim", "cosim.fmu"]
py-modules = ["oscillator_slave"]
[tool.setuptools.package-dir]
"" = "fmu_src/embedded"
"furuta_fmi" = "fmu_src/embedded/furuta_fmi"
"furuta_fmus" = "fmu_src/embedded/furuta_fmus"
"cosim" = "cosim"
""")
    packages = mutate.package_dirs(tmp_path)
    assert packages["furuta_fmi.native"] == "fmu_src/embedded/furuta_fmi/native"
    assert packages["cosim.fmu"] == "cosim/fmu"
    cases = {
        "fmu_src/embedded/furuta_fmi/lifecycle.py": "furuta_fmi/lifecycle.py",
        "fmu_src/embedded/furuta_fmi/native/instance.c": "furuta_fmi/native/instance.c",
        "fmu_src/embedded/furuta_fmus/Oscillator/model.py": "furuta_fmus/Oscillator/model.py",
        "fmu_src/embedded/furuta_model/dynamics.py": "furuta_model/dynamics.py",
        "fmu_src/embedded/oscillator_slave.py": "oscillator_slave.py",
        "cosim/fmu/common.py": "cosim/fmu/common.py",
        "docs/model.md": None,
    }
    assert {path: mutate.staged_path(path, packages) for path in cases} == cases


def test_the_package_table_counts_listed_survivors_apart():
    status = {
        "cosim.loop.x_run_steps__mutmut_1": "killed",
        "cosim.loop.x_run_steps__mutmut_2": "survived",
        "cosim.fmu.common.xǁRealPortǁget__mutmut_3": "survived",
        "cosim.fmu.common.xǁRealPortǁget__mutmut_4": "timeout",
        "furuta_model.grid.x_same_time__mutmut_1": "no tests",
        "furuta_model.grid.x_same_time__mutmut_2": "suspicious",
    }
    known = {"cosim.loop.x_run_steps__mutmut_2": "equivalent: ..."}
    table = mutate.package_table(status, known)
    assert list(table) == ["cosim", "furuta_model"]
    cosim = {k: v for k, v in table["cosim"].items() if v}
    assert cosim == {"killed": 1, "listed": 1, "survived": 1, "timeout": 1}
    assert {k: v for k, v in table["furuta_model"].items() if v} == {"no tests": 1, "other": 1}


def test_a_later_stage_replaces_its_verdicts_and_the_functions_that_changed():
    first = {
        "m.x_f__mutmut_1": "survived",
        "m.x_f__mutmut_2": "killed",
        "m.x_f__mutmut_3": "survived",
        "m.x_g__mutmut_1": "survived",
        "m.x_g__mutmut_2": "killed",
    }
    # g's survivor ran again with newer tests; f changed (one mutant fewer) and ran whole
    later = {
        "m.x_f__mutmut_1": "killed",
        "m.x_f__mutmut_2": "killed",
        "m.x_g__mutmut_1": "killed",
        "m.x_g__mutmut_2": "not run",
    }
    assert mutate.merged(first, later, {"m.x_f"}) == {
        "m.x_f__mutmut_1": "killed",
        "m.x_f__mutmut_2": "killed",
        "m.x_g__mutmut_1": "killed",
        "m.x_g__mutmut_2": "killed",
    }
    assert mutate.function_of("a.b.xǁCǁm__mutmut_12") == "a.b.xǁCǁm"
