"""The dependency rules of the layout, read from the source with :mod:`ast`.

Every module of ``cosim/``, ``controllers/`` and ``fmu_src/`` is parsed and all
its imports are collected, function-local ones included (a lazy import is a
dependency all the same).  The rules:

* the embedded code (``fmu_src/embedded/``, each folder named as the package
  it installs as: ``furuta_model``, the framework ``furuta_fmi``, the model
  folders ``furuta_fmus``; packaged into the FMUs) imports only the standard
  library, pythonfmu or pythonfmu3, other embedded modules and
  ``controllers`` (which the controller FMU packages alongside);
* the FMI framework ``furuta_fmi`` is generic: it imports no model (neither
  ``furuta_model`` nor ``furuta_fmus`` nor ``controllers``), only the grid's time
  rule ``furuta_model.grid`` (which every FMU embeds);
* the variable tables (``furuta_fmus``) are read by the slaves, the build steps
  (``fmu_src.packaging``) and, in the master, by ``cosim.variables`` alone;
  ``furuta_model`` and ``controllers`` (the tables' sources) never read them;
* no module outside the model folders (and the model package ``furuta_model``
  and the controllers, whose fields the tables list) builds a list of the
  FMUs' variables of its own: no literal of three or more of their names, no
  f-string that makes an ``_0``, ``_hat`` or ``der(`` name, no call that
  registers a variable outside ``furuta_fmi`` (:func:`list_violations`);
* only ``fmu_src/`` imports pythonfmu and pythonfmu3;
* fmpy is imported only by ``cosim/`` (not its studies) and by ``fmu_src/packaging``;
* ``controllers/`` imports only the model package ``furuta_model`` and the
  standard library, but for numpy and scipy inside the design functions of the LQR
  (``controllers.lqr``), never at a module's top (:func:`design_import_violations`):
  the controller FMU packages ``controllers``, and its build never loads them;
* scipy is imported only by the LQR design (``controllers.lqr``), the fit of ``identify``
  (``cosim.identification.fit``, inside its solver) and the cross-check's reference
  (``fmu_src.packaging.crosscheck``): nothing else in ``python -m cosim run``'s path pays for it;
* no import cycle between the project's modules.

Oracle: the rules as the README and the packages' docstrings state them; the
checker itself is run on small synthetic trees that break each rule, so a
checker that sees nothing cannot pass.
"""

from __future__ import annotations

import ast
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STDLIB = frozenset(sys.stdlib_module_names)
#: Source folders and the import name of their root (None: its modules install top-level).
#: The modules that may import scipy (see the module docstring).
SCIPY_IMPORTERS = ("controllers.lqr", "cosim.identification.fit", "fmu_src.packaging.crosscheck")
#: The controllers whose design may import these inside its functions (module docstring).
DESIGN_IMPORTERS, DESIGN_PACKAGES = ("controllers.lqr",), ("numpy", "scipy")
SOURCE_ROOTS = (
    ("cosim", "cosim"),
    ("controllers", "controllers"),
    ("fmu_src", "fmu_src"),
    ("fmu_src/embedded", None),
)
#: The folder of fmu_src whose modules and packages install top-level.
_INSTALLED_APART = ("embedded",)
#: Where the embedded code lives (a path part).
EMBEDDED_PARTS = frozenset(_INSTALLED_APART)


@dataclass(frozen=True)
class Import:
    """One imported module name, as written and resolved against the project."""

    module: str  # the importing module
    target: str  # the absolute name imported (a module, or the module of a name)
    line: int


def module_names(root: Path) -> dict[str, Path]:
    """Import name -> file of every project module under ``root``."""
    names = {}
    for folder, package in SOURCE_ROOTS:
        base = root / folder
        if not base.is_dir():
            continue
        for path in sorted(base.rglob("*.py")):
            rel = path.relative_to(base)
            if package == "fmu_src" and rel.parts[0] in _INSTALLED_APART:
                continue  # installed under its own name, by its own root
            parts = list(rel.with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            name = ".".join(([package] if package else []) + parts)
            if name:
                names[name] = path
    return names


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    parts = module.split(".")
    package = parts if is_package else parts[:-1]
    base = package[: len(package) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def read_imports(root: Path) -> tuple[dict[str, Path], list[Import]]:
    """Every project module under ``root`` and every import in it (function-local too)."""
    names = module_names(root)
    imports = []
    for module, path in names.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                imports += [Import(module, a.name, node.lineno) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(module, is_package, node)
                for alias in node.names:
                    # ``from pkg import sub`` imports the module pkg.sub when there is one.
                    sub = f"{base}.{alias.name}"
                    imports.append(Import(module, sub if sub in names else base, node.lineno))
    return names, imports


def _top(name: str) -> str:
    return name.split(".")[0]


def _is_under(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


#: The one time rule, which the FMI framework reads too (every FMU embeds furuta_model).
TIME_RULE = "furuta_model.grid"
#: The packages that export Python classes as FMUs (FMI 2.0 and FMI 3.0).
FMU_EXPORTERS = ("pythonfmu", "pythonfmu3")


def rule_violations(names: dict[str, Path], imports: list[Import]) -> list[str]:
    """One line per import that breaks a rule of the module docstring."""
    embedded = {m for m, p in names.items() if EMBEDDED_PARTS & set(p.parts)}
    embedded_tops = {_top(m) for m in embedded}
    problems = []
    for imp in imports:
        top = _top(imp.target)
        where = f"{imp.module} (line {imp.line}) imports {imp.target}"
        if (
            imp.module in embedded
            and top not in STDLIB | set(FMU_EXPORTERS) | {"controllers"} | embedded_tops
        ):
            problems.append(
                f"{where}: embedded code imports only the standard library, "
                f"pythonfmu, pythonfmu3 and embedded modules"
            )
        if (
            top in FMU_EXPORTERS
            and imp.module not in embedded
            and not _is_under(imp.module, "fmu_src")
        ):
            problems.append(f"{where}: only fmu_src/ imports {top}")
        if top == "fmpy" and not (
            _is_under(imp.module, "cosim") or _is_under(imp.module, "fmu_src.packaging")
        ):
            problems.append(f"{where}: only cosim/ and fmu_src/packaging import fmpy")
        if top == "fmpy" and _is_under(imp.module, "cosim.studies"):
            problems.append(f"{where}: the studies reach the FMU through cosim.plant")
        if (
            _is_under(imp.module, "controllers")
            and top not in STDLIB | {"furuta_model", "controllers"}
            and not (imp.module in DESIGN_IMPORTERS and top in DESIGN_PACKAGES)
        ):
            problems.append(
                f"{where}: controllers/ imports only furuta_model and the standard library"
            )
        if top == "scipy" and not any(_is_under(imp.module, m) for m in SCIPY_IMPORTERS):
            problems.append(f"{where}: only {', '.join(SCIPY_IMPORTERS)} import scipy")
        if (
            _is_under(imp.module, "furuta_fmi")
            and top in ("furuta_model", "furuta_fmus", "controllers")
            and imp.target != TIME_RULE
        ):
            problems.append(f"{where}: the FMI framework imports no model")
        if top == "furuta_fmus" and not _may_read_tables(imp.module, embedded):
            problems.append(
                f"{where}: the variable tables are read by the slaves, the "
                f"build and cosim.variables only"
            )
    return problems


def _may_read_tables(module: str, embedded: set) -> bool:
    if (
        _is_under(module, "furuta_model")
        or _is_under(module, "controllers")
        or _is_under(module, "furuta_fmi")
    ):
        return False
    return (
        module in embedded or _is_under(module, "fmu_src.packaging") or module == "cosim.variables"
    )


#: Calls that register an FMU variable (pythonfmu, pythonfmu3): the adapters' only.
_REGISTERING = {"register_variable", "Real", "Float64", "Integer", "Int32"}
#: Where the variable lists may be written: the tables and their sources.
LIST_OWNERS = ("furuta_fmus", "furuta_model", "controllers")


def fmu_variable_names() -> frozenset:
    """The names of every variable of the project's FMUs, from their tables."""
    from furuta_fmus.FurutaPendulum import TABLE as plant
    from furuta_fmus.SmcAnnController import TABLE as controller

    return frozenset(v.name for table in (plant, controller) for v in table)


def list_violations(names: dict[str, Path], variables: frozenset) -> list[str]:
    """One line per place outside :data:`LIST_OWNERS` that lists the FMUs' variables itself."""
    problems = []
    for module, path in names.items():
        if any(_is_under(module, owner) for owner in LIST_OWNERS):
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            where = f"{module} (line {getattr(node, 'lineno', '?')})"
            strings = []
            if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
                strings = [e.value for e in node.elts if isinstance(e, ast.Constant)]
            elif isinstance(node, ast.Dict):
                strings = [k.value for k in node.keys if isinstance(k, ast.Constant)]
            listed = sorted({v for v in strings if isinstance(v, str)} & variables)
            if len(listed) >= 3:
                problems.append(f"{where} lists the FMU variables {', '.join(listed)}")
            if isinstance(node, ast.JoinedStr):
                texts = [v.value for v in node.values if isinstance(v, ast.Constant)]
                if any(t in ("_0", "_hat") or t.startswith("der(") for t in texts):
                    problems.append(f"{where} makes FMU variable names: {ast.unparse(node)}")
            if isinstance(node, ast.Call) and not _is_under(module, "furuta_fmi"):
                called = (
                    node.func.attr
                    if isinstance(node.func, ast.Attribute)
                    else getattr(node.func, "id", "")
                )
                if called in _REGISTERING:
                    problems.append(f"{where} registers an FMU variable ({called})")
    return problems


def find_cycle(names: dict[str, Path], imports: list[Import]) -> list[str] | None:
    """An import cycle between project modules (``[a, b, ..., a]``), or None."""
    graph: dict[str, set[str]] = {m: set() for m in names}
    for imp in imports:
        if imp.target in names and imp.target != imp.module:
            graph[imp.module].add(imp.target)
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state:
            found = visit(start)
            if found:
                return found
    return None


# -- the project ----------------------------------------------------------------


@pytest.fixture(scope="module")
def project():
    return read_imports(ROOT)


def test_every_package_is_read(project):
    names, imports = project
    # A few modules of each area, so that a wrong root cannot make the rules vacuous.
    for name in (
        "cosim.cli",
        "cosim.plant",
        "cosim.studies.sweep.execute",
        "cosim.studies.report.runs",
        "controllers.smc",
        "furuta_model.dynamics",
        "fmu_src.packaging.models",
        "fmu_src.packaging.build",
        "fmu_src.packaging.crosscheck.check",
        "furuta_fmi.fmi2",
        "furuta_fmus.FurutaPendulum.variables",
    ):
        assert name in names, name
    importers = {(i.module, _top(i.target)) for i in imports}
    # function-local imports are read: fmpy is imported only inside functions here
    assert ("cosim.fmu.common", "fmpy") in importers
    assert ("fmu_src.packaging.crosscheck.check", "fmpy") in importers
    assert ("furuta_fmi.fmi2", "pythonfmu") in importers


def test_dependency_rules(project):
    problems = rule_violations(*project)
    assert problems == [], "\n".join(problems)


def test_no_module_lists_the_fmu_variables_of_its_own(project):
    problems = list_violations(project[0], fmu_variable_names())
    assert problems == [], "\n".join(problems)


def test_modules_stay_small():
    """A module does one job: at about 400 lines, the second job hiding in it is split off."""
    names, _ = read_imports(ROOT)
    long = {
        m: n
        for m, p in names.items()
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > 400
        and not _is_under(m, "controllers")
    }
    assert long == {}, long


def test_no_import_cycles(project):
    cycle = find_cycle(*project)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_package_docstrings_say_what_they_may_import(project):
    names, _ = project
    for name, path in names.items():
        if path.name != "__init__.py":
            continue
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8")))
        assert doc, f"{name} has no docstring"
        paragraphs = doc.split("\n\n")
        # line 1: what the package is; line 3 (after the blank line): what it may import
        assert len(paragraphs) > 1 and paragraphs[1].startswith("May import"), (
            f"{name}: its docstring does not say, second, what it may import"
        )


# -- the checker on trees that break the rules ------------------------------------


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return tmp_path


BROKEN = {
    "controllers/__init__.py": "import math\nfrom .smc import x\n",
    "controllers/smc.py": "def f():\n    import fmpy  # local, still a dependency\n",
    "cosim/__init__.py": "",
    "cosim/studies/__init__.py": "",
    "cosim/studies/sweep/__init__.py": "from .run import y\n",
    "cosim/studies/sweep/run.py": "def g():\n    from . import plugin\n",
    "cosim/studies/sweep/plugin.py": "from . import y\nimport fmpy.util\n",
    "cosim/tool.py": "import pythonfmu\nimport pythonfmu3\n",
    "cosim/loop.py": "def f():\n    from scipy.linalg import expm\n",
    "fmu_src/__init__.py": "",
    "fmu_src/embedded/slave.py": "import numpy\nimport pythonfmu\nimport furuta_model\n",
    "fmu_src/embedded/furuta_model/__init__.py": "from fmu_src.packaging import build\n",
    "fmu_src/packaging/__init__.py": "",
    "fmu_src/packaging/build.py": "import pythonfmu\nimport fmpy\nimport furuta_model\n",
    "fmu_src/embedded/furuta_fmi/__init__.py": "",
    "fmu_src/embedded/furuta_fmi/fmi2.py": "import pythonfmu\nfrom furuta_model import dynamics\n",
    "fmu_src/embedded/furuta_fmus/__init__.py": "from furuta_fmi import AUTHOR\n",
    "fmu_src/embedded/furuta_fmi/lifecycle.py": "from furuta_model.grid import same_time\n",
    "cosim/run_rules.py": "from furuta_fmus.FurutaPendulum import TABLE\n",
}


def test_checker_reports_every_broken_rule(tmp_path):
    names, imports = read_imports(_tree(tmp_path, BROKEN))
    assert "slave" in names and "furuta_model" in names and "cosim.studies.sweep.run" in names
    problems = rule_violations(names, imports)
    expected = [
        "controllers.smc (line 2) imports fmpy: only cosim/ and fmu_src/packaging import fmpy",
        "controllers.smc (line 2) imports fmpy: controllers/ imports only",
        "cosim.studies.sweep.plugin (line 2) imports fmpy.util: the studies",
        "cosim.tool (line 1) imports pythonfmu: only fmu_src/",
        "cosim.tool (line 2) imports pythonfmu3: only fmu_src/",
        "cosim.loop (line 2) imports scipy.linalg: only controllers.lqr",
        "slave (line 1) imports numpy: embedded code",
        "furuta_model (line 1) imports fmu_src.packaging.build: embedded code",
        "furuta_fmi.fmi2 (line 2) imports furuta_model: the FMI framework",
        "cosim.run_rules (line 1) imports furuta_fmus.FurutaPendulum: the variable tables",
    ]
    for start in expected:
        assert sum(p.startswith(start) for p in problems) == 1, (start, problems)
    assert len(problems) == len(expected), problems


def test_checker_finds_a_cycle_through_a_local_import(tmp_path):
    names, imports = read_imports(_tree(tmp_path, BROKEN))
    cycle = find_cycle(names, imports)
    assert cycle is not None and cycle[0] == cycle[-1]
    assert set(cycle) == {
        "cosim.studies.sweep",
        "cosim.studies.sweep.run",
        "cosim.studies.sweep.plugin",
    }


def test_checker_passes_a_tree_without_cycles(tmp_path):
    # the two cycles of BROKEN cut: plugin -> sweep, and build <-> furuta_model
    files = {
        **BROKEN,
        "cosim/studies/sweep/plugin.py": "import fmpy.util\n",
        "fmu_src/packaging/build.py": "import pythonfmu\nimport fmpy\n",
    }
    names, imports = read_imports(_tree(tmp_path, files))
    assert find_cycle(names, imports) is None


def test_list_checker_reports_each_way_of_listing_the_variables(tmp_path):
    variables = frozenset({"theta1", "theta2", "omega1", "m2"})
    files = {
        "cosim/__init__.py": "",
        "cosim/ports.py": (
            'NAMES = ("theta1", "theta2", "omega1")\n'
            'UNITS = {"theta1": "rad", "theta2": "rad", "m2": "kg"}\n'
            'def f(n):\n    return f"{n}_0"\n'
            "def g(slave, v):\n    slave.register_variable(v)\n"
        ),
        "cosim/reader.py": 'def h(frame):\n    return frame["theta1"], ("theta2", "x", "y")\n',
        "controllers/__init__.py": 'STATE = ("theta1", "theta2", "omega1")\n',
        "fmu_src/__init__.py": "",
        "fmu_src/embedded/furuta_fmus/__init__.py": 'ALL = ["theta1", "theta2", "omega1"]\n',
    }
    names, _ = read_imports(_tree(tmp_path, files))
    problems = list_violations(names, variables)
    assert sorted(problems) == sorted(
        [
            "cosim.ports (line 1) lists the FMU variables omega1, theta1, theta2",
            "cosim.ports (line 2) lists the FMU variables m2, theta1, theta2",
            "cosim.ports (line 4) makes FMU variable names: f'{n}_0'",
            "cosim.ports (line 6) registers an FMU variable (register_variable)",
        ]
    ), problems


# -- a model is a folder: found, never listed ----------------------------------------
# Every model folder of furuta_fmus is found (by the build, the packaging, the tests);
# no module outside the model folders, and not pyproject.toml, lists models
# (model_list_violations), so that a new folder needs no edit elsewhere.

#: The models package (a model is a folder there that declares its BUILD).
MODELS_PACKAGE = Path("fmu_src", "embedded", "furuta_fmus")


def model_names(root: Path) -> frozenset[str]:
    """The model folders of the tree ``root``: every package folder of the models package."""
    base = root / MODELS_PACKAGE
    return (
        frozenset(p.name for p in base.iterdir() if (p / "__init__.py").is_file())
        if base.is_dir()
        else frozenset()
    )


def _named_models(node, models) -> set[str]:
    """The model names a collection literal holds: as items, dict keys, or string arguments
    of the calls it holds (``(Edition("FurutaPendulum", ...), ...)``)."""
    items = list(node.keys) + list(node.values) if isinstance(node, ast.Dict) else node.elts
    found = set()
    for item in items:
        for sub in [item, *(item.args if isinstance(item, ast.Call) else ())]:
            if isinstance(sub, ast.Constant) and isinstance(sub.value, str):
                found |= {m for m in models if sub.value == m or sub.value.endswith(f".{m}")}
    return found


def model_list_violations(root: Path) -> list[str]:
    """One line per place that lists model folders instead of finding them: a collection
    literal in a project module that names two or more models, and pyproject.toml naming a
    model (its packages and package data must find every folder)."""
    models = model_names(root)
    problems = []
    for module, path in module_names(root).items():
        if MODELS_PACKAGE.parts[-1] in path.parts:  # a model's own folder names itself
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.List, ast.Tuple, ast.Set, ast.Dict)):
                named = _named_models(node, models)
                if len(named) > 1:
                    problems.append(
                        f"{module} (line {node.lineno}) lists the models {', '.join(sorted(named))}"
                    )
    pyproject = root / "pyproject.toml"
    if pyproject.is_file():
        for number, line in enumerate(pyproject.read_text(encoding="utf-8").splitlines(), 1):
            named = sorted(m for m in models if m in line)
            if named:
                problems.append(f"pyproject.toml (line {number}) names the model {named[0]}")
    return problems


def test_every_model_folder_is_found_not_listed():
    assert {"FurutaPendulum", "SmcAnnController"} <= model_names(ROOT)
    assert model_list_violations(ROOT) == []


def test_the_build_finds_every_model_folder():
    from fmu_src.packaging.build import EDITIONS
    from fmu_src.packaging.models import model_folders

    assert {m.identifier for m in model_folders(ROOT)} == model_names(ROOT)
    assert {e.model for e in EDITIONS} == model_names(ROOT)


def test_model_list_checker_reports_each_list(tmp_path):
    files = {
        "fmu_src/__init__.py": "",
        "fmu_src/embedded/furuta_fmus/__init__.py": "",
        # a model's own folder may name itself and others (its declaration)
        "fmu_src/embedded/furuta_fmus/Alpha/__init__.py": 'BUILD = {}\nME = ("Alpha", "Beta")\n',
        "fmu_src/embedded/furuta_fmus/Beta/__init__.py": "",
        "fmu_src/embedded/furuta_fmus/notes/readme.md": "not a package: not a model\n",
        "fmu_src/packaging/__init__.py": "",
        "fmu_src/packaging/build.py": (
            'EDITIONS = (Edition("Alpha", 2), Edition("Beta", 2))\nONE = ("Alpha", 2)\n'
        ),
        "fmu_src/packaging/native.py": 'MODELS = {"Alpha": f, "Beta": g}\n',
        "cosim/__init__.py": "",
        "cosim/plant.py": 'PLANT = "Alpha"\nPACKAGES = ["furuta_fmus.Alpha", "furuta_fmus.Beta"]\n',
        "pyproject.toml": '[x]\n"furuta_fmus.Beta" = ["*.md"]\n',
    }
    root = _tree(tmp_path, files)
    assert model_names(root) == {"Alpha", "Beta"}
    assert sorted(model_list_violations(root)) == sorted(
        [
            "fmu_src.packaging.build (line 1) lists the models Alpha, Beta",
            "fmu_src.packaging.native (line 1) lists the models Alpha, Beta",
            "cosim.plant (line 2) lists the models Alpha, Beta",
            "pyproject.toml (line 2) names the model Beta",
        ]
    )


# -- the hand-written C holds no message text of a model rule --------------------------------
#
# The native edition's refusals are generated into each model's C from its Python
# (fmu_src/packaging/native); the framework's C around them is written once for every
# model.  The messages of the models' rules are asked of the Python here, by breaking
# each rule through the FMI 2.0 slave of every model folder (a slave made of the
# folder's model hooks and the adapter, as the FMU's is): a bad value of each
# parameter, each input, the step size, the time.

#: Values that break a parameter's, an input's or a step's rule (and the integers'),
#: and the text after which a refusal's message is the model's problem.
_BAD_FLOATS = (float("nan"), float("inf"), float("-inf"), -1.0, 0.0)
_BAD_INTEGERS = (-1, 1000)
_REFUSED = "refused: "
#: A finite input so large that a step's state overflows (a discarded step).
_DIVERGING = 1e100
#: A C literal needs this many characters besides its printf conversions to be
#: compared: "%s: %s" or "%s refused: %s" say nothing of a rule.
_MIN_FIXED_TEXT = 12
_PRINTF = r"%[-+ #0]*\d*(?:\.\d+)?(?:ll|l|h|z)?[diouxXeEfgGsc]"


def _model_slaves():
    """The FMI 2.0 slave class of every model folder of ``furuta_fmus``."""
    import importlib
    import pkgutil

    import furuta_fmus
    from furuta_fmi.fmi2 import TableSlave

    for info in pkgutil.iter_modules(furuta_fmus.__path__):
        if not info.ispkg:
            continue
        model = importlib.import_module(f"furuta_fmus.{info.name}.model")
        for hooks in vars(model).values():
            if (
                isinstance(hooks, type)
                and hooks.__module__ == model.__name__
                and hasattr(hooks, "build_model")
            ):
                yield type(info.name, (hooks, TableSlave), {})


def _said(slave_class, setup=(), inputs=(), steps=()) -> list:
    """The messages of one run: set ``setup`` in initialization mode, then the inputs,
    then the steps (current time, step size)."""
    s = slave_class(instance_name="probe", resources=None)
    table = s.TABLE
    vr = {v.name: k for k, v in s.vars.items()}

    def put(name, value):
        if table[name].type == "Integer":
            s.set_integer([vr[name]], [value])
        else:
            s.set_real([vr[name]], [value])

    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    for name, value in setup:
        put(name, value)
    s.exit_initialization_mode()
    for name, value in inputs:
        put(name, value)
    for t, h in steps:
        s.do_step(t, h)
    return [m.msg for m in s.log_queue]


def model_rule_messages() -> set:
    """What the models' Python rules say when broken (the problem, after "refused: ")."""
    said = []
    for cls in _model_slaves():
        table = cls.TABLE
        h = table.default_experiment[2]
        for name in (*table.parameters, *table.initial_values.values()):
            bad = _BAD_INTEGERS if table[name].type == "Integer" else _BAD_FLOATS
            for value in bad:
                said += _said(cls, setup=[(name, value)], steps=[(0.0, h)])
        for name in table.inputs:
            for value in (*_BAD_FLOATS[:2], _DIVERGING):
                said += _said(cls, inputs=[(name, value)], steps=[(0.0, h)])
        for t, step in (
            (0.0, _BAD_FLOATS[0]),
            (0.0, 0.0),
            (0.0, -h),
            (0.0, 1e300),
            (1.25, h),
            (0.0, 1.25 * h),
        ):
            said += _said(cls, steps=[(t, step)])
    return {m.rsplit(_REFUSED, 1)[-1] for m in said}


def c_literals(text: str) -> list:
    """(line, text) of every string literal of C source ``text``, adjacent literals joined,
    comments skipped."""
    literals, i, line, n = [], 0, 1, len(text)
    joining = False  # only whitespace or comments since the last literal
    while i < n:
        c = text[i]
        if text.startswith("/*", i):
            end = text.find("*/", i + 2)
            end = n if end < 0 else end + 2
            line += text.count("\n", i, end)
            i = end
        elif text.startswith("//", i):
            end = text.find("\n", i)
            i = n if end < 0 else end
        elif c == "'":
            end = i + 1
            while end < n and text[end] != "'":
                end += 2 if text[end] == "\\" else 1
            i, joining = end + 1, False
        elif c == '"':
            end, chars = i + 1, []
            while end < n and text[end] != '"':
                if text[end] == "\\" and end + 1 < n:
                    chars.append(
                        {"n": "\n", "t": "\t", "0": "\0"}.get(text[end + 1], text[end + 1])
                    )
                    end += 2
                else:
                    chars.append(text[end])
                    end += 1
            if joining and literals:
                literals[-1] = (literals[-1][0], literals[-1][1] + "".join(chars))
            else:
                literals.append((line, "".join(chars)))
            i, joining = end + 1, True
        else:
            if c == "\n":
                line += 1
            elif not c.isspace():
                joining = False
            i += 1
    return literals


def model_message_violations(root: Path, messages) -> list:
    """Each string literal of the hand-written C (``FRAMEWORK`` under ``root``) that is, or
    formats like, a part of a model rule's message."""
    import re

    from fmu_src.packaging.native import FRAMEWORK

    problems = []
    for path in sorted((root / FRAMEWORK).glob("*.[ch]")):
        for line, literal in c_literals(path.read_text(encoding="utf-8")):
            pieces = [p.replace("%%", "%") for p in re.split(_PRINTF, literal)]
            if sum(len(p) for p in pieces) < _MIN_FIXED_TEXT:
                continue
            pattern = re.compile(".+?".join(re.escape(p) for p in pieces), re.DOTALL)
            said = sorted(m for m in messages if pattern.search(m))
            if said:
                problems.append(
                    f"{path.relative_to(root)} (line {line}) writes a message of a "
                    f"model rule: {literal!r} (the Python says {said[0]!r})"
                )
    return problems


def test_the_hand_written_c_holds_no_message_of_a_model_rule():
    messages = model_rule_messages()
    assert len(messages) >= 10, messages  # every folder's rules were broken and answered
    assert model_message_violations(ROOT, messages) == []


def test_message_checker_finds_a_model_rule_written_into_the_framework(tmp_path):
    from fmu_src.packaging.native import FRAMEWORK

    messages = model_rule_messages()
    folder = tmp_path / FRAMEWORK
    folder.mkdir(parents=True)
    (folder / "instance.c").write_text(
        '/* "input %s must be finite, got %s" in a comment is no literal */\n'
        'static const char OK[] = "doStep refused: %s";\n'
        "void f(char *buf, double t)\n{\n"
        '    snprintf(buf, 64, "input %s must be finite, got %s", "tau", "nan");\n'
        '    snprintf(buf, 64, "communication step size must be "\n'
        '                      "finite and > 0, got %s", "0.0");\n'
        '    snprintf(buf, 64, "%s is not the FMU\'s time %s s (steps must be contiguous)",\n'
        '             "1.0", "0.0");\n}\n',
        encoding="utf-8",
    )
    (folder / "model.h").write_text('#include "model_config.h"\n', encoding="utf-8")
    problems = model_message_violations(tmp_path, messages)
    assert [p.split(" writes")[0] for p in problems] == [
        f"{Path(FRAMEWORK, 'instance.c')} (line {n})" for n in (5, 6, 8)
    ], problems


# -- one loop: only the master's core steps a plant over time ----------------------

#: The master's core: the one loop of the communication points (cosim.loop).
MASTER_CORE = "cosim.loop.run_steps"
#: Functions that step a plant over time and are not a master, each with the reason.
NOT_MASTERS = {
    "cosim.identification.simulate.Simulator.angles": (
        "replays a recording open loop, at the recording's own sample times (not a grid)"
    ),
}
#: The names of a plant's step (the drivers' do_step, an instance's bound raw_do_step).
_STEP_CALLS = frozenset({"do_step", "raw_do_step"})


def _own_nodes(node):
    """The nodes of ``node``'s body, not those of the functions defined in it."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        yield child
        yield from _own_nodes(child)


def _names_a_step(node, aliases: set) -> bool:
    """True if the expression ``node`` mentions a plant's step or a name bound to one."""
    return any(
        (isinstance(n, ast.Attribute) and n.attr in _STEP_CALLS)
        or (isinstance(n, ast.Name) and n.id in aliases)
        for n in ast.walk(node)
    )


def _is_time_loop(node) -> bool:
    """A loop over the steps of a run: ``while``, or ``for`` over ``range(...)``."""
    if isinstance(node, ast.While):
        return True
    return (
        isinstance(node, ast.For)
        and isinstance(node.iter, ast.Call)
        and isinstance(node.iter.func, ast.Name)
        and node.iter.func.id == "range"
    )


def _functions(tree, prefix: str):
    """``(qualified name, def node, names bound in its enclosing functions)`` of every function."""

    def visit(node, qualname, outer):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.ClassDef):
                yield from visit(child, f"{qualname}.{child.name}", outer)
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{qualname}.{child.name}"
                yield name, child, outer
                yield from visit(child, name, outer | _step_aliases(child, outer))

    yield from visit(tree, prefix, frozenset())


def _step_aliases(fn, outer) -> frozenset:
    """The names ``fn`` binds to a plant's step: ``step = plant.do_step``, a loop target
    over what holds steps (``for do_step, start, inst in steps``), and ``do_step`` itself."""
    aliases = {"do_step", *outer}
    changed = True
    while changed:
        changed = False
        for node in _own_nodes(fn):
            targets, value = [], None
            if isinstance(node, ast.Assign):
                targets, value = node.targets, node.value
            elif isinstance(node, (ast.For, ast.comprehension)):
                targets, value = [node.target], node.iter
            if value is None or not _names_a_step(value, aliases):
                continue
            for target in targets:
                for n in ast.walk(target):
                    if isinstance(n, ast.Name) and n.id not in aliases:
                        aliases.add(n.id)
                        changed = True
    return frozenset(aliases)


def stepping_loops(names: dict[str, Path]) -> list[str]:
    """``module.function (line N)`` of every function that calls a plant's step inside a
    loop over time (:func:`_is_time_loop`), nested loops included."""
    found = []
    for module, path in names.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for qualname, fn, outer in _functions(tree, module):
            aliases = _step_aliases(fn, outer)
            for loop in (n for n in _own_nodes(fn) if _is_time_loop(n)):
                calls = [
                    n
                    for n in _own_nodes(loop)
                    if isinstance(n, ast.Call) and _names_a_step(n.func, aliases)
                ]
                if calls:
                    found.append(f"{qualname} (line {calls[0].lineno})")
                    break
    return found


def test_only_the_masters_core_steps_a_plant_in_a_loop(project):
    found = {entry.split(" (line")[0] for entry in stepping_loops(project[0])}
    allowed = {MASTER_CORE, *NOT_MASTERS}
    assert found - allowed == set(), sorted(found - allowed)
    # the checker sees a real loop of the project (the replay), so it is not blind
    assert set(NOT_MASTERS) <= found
    assert MASTER_CORE.rpartition(".")[0] in project[0]


def test_loop_checker_finds_each_way_of_stepping_a_plant(tmp_path):
    files = {
        "cosim/__init__.py": "",
        # the loops of before: a driver's method, its alias, the system's bound calls
        "cosim/loop.py": (
            "def run(plant, n):\n"
            "    for k in range(n + 1):\n"
            "        plant.do_step(k, 1.0, 0.0)\n"
            "def with_sensor(plant, n):\n"
            "    step = plant.do_step\n"
            "    k = 0\n"
            "    while k < n:\n"
            "        if not step(k, 1.0, 0.0):\n"
            "            return\n"
            "        k += 1\n"
        ),
        "cosim/system.py": (
            "class Run:\n"
            "    def run(self, n):\n"
            "        steps = [i.raw_do_step(0.1) for i in self.instances]\n"
            "        for k in range(n):\n"
            "            for do_step, start, inst in steps:\n"
            "                do_step()\n"
        ),
        "cosim/cli.py": (
            "def run_command(plant, n):\n"
            "    def inner():\n"
            "        pass\n"
            "    for k in range(n):\n"
            "        ok = plant.do_step(k, 0.1, 0.0)\n"
        ),
        # not loops over time: one step, and a loop over the components of one step
        "cosim/fine.py": (
            "def one(plant):\n"
            "    return plant.do_step(0.0, 0.1, 0.0)\n"
            "def each(steps):\n"
            "    for do_step, start, inst in steps:\n"
            "        do_step()\n"
            "def no_step(plant, n):\n"
            "    for k in range(n):\n"
            "        plant.outputs()\n"
        ),
    }
    names, _ = read_imports(_tree(tmp_path, files))
    assert sorted(stepping_loops(names)) == [
        "cosim.cli.run_command (line 5)",
        "cosim.loop.run (line 3)",
        "cosim.loop.with_sensor (line 8)",
        "cosim.system.Run.run (line 6)",
    ]


# -- one time rule: the grid's tolerance is written in furuta_model only ------------------

#: The value of the grid's time tolerance (furuta_model.grid.TIME_TOLERANCE).
GRID_TOLERANCE_VALUE = 1e-9


def tolerance_constants(names: dict[str, Path], owner: str = "furuta_model") -> list[str]:
    """``module (line N) NAME`` of every module-level constant of 1e-9 outside ``owner``."""
    found = []
    for module, path in names.items():
        if owner and _is_under(module, owner):
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in tree.body:
            if isinstance(node, ast.Assign):
                targets, value = node.targets, node.value
            elif isinstance(node, ast.AnnAssign) and node.value is not None:
                targets, value = [node.target], node.value
            else:
                continue
            if (
                isinstance(value, ast.Constant)
                and type(value.value) is float
                and value.value == GRID_TOLERANCE_VALUE
            ):
                found += [f"{module} (line {node.lineno}) {ast.unparse(t)}" for t in targets]
    return found


def test_no_module_but_furuta_model_writes_the_time_tolerance(project):
    assert tolerance_constants(project[0]) == []
    # without the exemption the scan finds the one place where it is written
    assert [e.split(" (")[0] for e in tolerance_constants(project[0], owner="")] == [
        "furuta_model.grid"
    ]


def test_tolerance_checker_finds_a_constant_of_its_own(tmp_path):
    files = {
        "cosim/__init__.py": "",
        "cosim/master.py": "GRID_TOLERANCE = 1e-9\nOTHER = 1e-6\n",
        "cosim/studies/__init__.py": "",
        "cosim/studies/runs.py": (
            "TIME_TOLERANCE: float = 1e-9\ndef f(t):\n    slack = 1e-9\n    return t + slack\n"
        ),
        "fmu_src/embedded/furuta_model/__init__.py": "",
        "fmu_src/embedded/furuta_model/grid.py": "TIME_TOLERANCE = 1e-9\n",
    }
    names, _ = read_imports(_tree(tmp_path, files))
    assert sorted(tolerance_constants(names)) == [
        "cosim.master (line 1) GRID_TOLERANCE",
        "cosim.studies.runs (line 1) TIME_TOLERANCE",
    ]


# -- a controller's design imports numpy and scipy inside its functions only ------


def _outside_functions(tree: ast.AST):
    """Every node of ``tree`` that is not inside a function (module level, class bodies,
    if/try blocks at the top)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        stack += [
            c
            for c in ast.iter_child_nodes(node)
            if not isinstance(c, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
        ]


def design_import_violations(names: dict[str, Path]) -> list[str]:
    """One line per import of numpy or scipy by ``controllers/`` outside a function.

    The controller FMU packages ``controllers``: a design that needs them imports
    them in its design function, so that importing the package (the FMU's build and
    the FMU itself) loads neither.
    """
    problems = []
    for module, path in names.items():
        if not _is_under(module, "controllers"):
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in _outside_functions(tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                targets = [node.module or ""]
            else:
                continue
            problems += [
                f"{module} (line {node.lineno}) imports {t} outside a function: "
                f"a controller's design imports it in its design function"
                for t in targets
                if _top(t) in DESIGN_PACKAGES
            ]
    return sorted(problems)


def test_controllers_import_numpy_and_scipy_inside_functions_only(project):
    names, imports = project
    assert design_import_violations(names) == []
    # not vacuous: the LQR's design does import them, inside its functions
    importers = {(i.module, _top(i.target)) for i in imports}
    assert {("controllers.lqr", "numpy"), ("controllers.lqr", "scipy")} <= importers


def test_design_checker_reports_each_import_outside_a_function(tmp_path):
    files = {
        "controllers/__init__.py": "",
        "controllers/lqr.py": (
            "import numpy\nif True:\n    from scipy import linalg\n"
            "def design():\n    import scipy.linalg\n"
            "class C:\n    import numpy as np\n"
            "    def f(self):\n        from numpy import zeros\n"
        ),
        "controllers/smc.py": "def f():\n    import scipy\n",
        "cosim/__init__.py": "import numpy\n",
    }
    names, imports = read_imports(_tree(tmp_path, files))
    assert design_import_violations(names) == [
        "controllers.lqr (line 1) imports numpy outside a function: a controller's design "
        "imports it in its design function",
        "controllers.lqr (line 3) imports scipy outside a function: a controller's design "
        "imports it in its design function",
        "controllers.lqr (line 7) imports numpy outside a function: a controller's design "
        "imports it in its design function",
    ]
    # inside a function, only the LQR's design may: another controller module may not at all
    problems = rule_violations(names, imports)
    assert [p for p in problems if p.startswith("controllers.smc")] == [
        "controllers.smc (line 2) imports scipy: controllers/ imports only furuta_model and "
        "the standard library",
        "controllers.smc (line 2) imports scipy: only controllers.lqr, "
        "cosim.identification.fit, fmu_src.packaging.crosscheck import scipy",
    ]
    assert not [p for p in problems if p.startswith("controllers.lqr")]
