"""The dependency rules of the layout, read from the source with :mod:`ast`.

Every module of ``cosim/``, ``controllers/`` and ``fmu_src/`` is parsed and all
its imports are collected, function-local ones included (a lazy import is a
dependency all the same).  The rules:

* the embedded code (``fmu_src/embedded/``, ``fmu_src/framework/`` installed as
  ``furuta_fmi``, ``fmu_src/models/`` installed as ``furuta_fmus``: packaged
  into the FMUs) imports only the standard library, pythonfmu or pythonfmu3,
  other embedded modules and ``controllers`` (which the controller FMU
  packages alongside);
* the FMI framework ``furuta_fmi`` is generic: it imports no model (neither
  ``furuta_model`` nor ``furuta_fmus`` nor ``controllers``);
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
SOURCE_ROOTS = (("cosim", "cosim"), ("controllers", "controllers"), ("fmu_src", "fmu_src"),
                ("fmu_src/embedded", None), ("fmu_src/framework", "furuta_fmi"),
                ("fmu_src/models", "furuta_fmus"))
#: The folders of fmu_src that install under names of their own.
_INSTALLED_APART = ("embedded", "framework", "models")
#: Where the embedded code lives (a path part).
EMBEDDED_PARTS = frozenset(_INSTALLED_APART)


@dataclass(frozen=True)
class Import:
    """One imported module name, as written and resolved against the project."""

    module: str   # the importing module
    target: str   # the absolute name imported (a module, or the module of a name)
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
    base = package[:len(package) - (node.level - 1)]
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
        if imp.module in embedded and top not in STDLIB | set(FMU_EXPORTERS) \
                | {"controllers"} | embedded_tops:
            problems.append(f"{where}: embedded code imports only the standard library, "
                            f"pythonfmu, pythonfmu3 and embedded modules")
        if top in FMU_EXPORTERS and imp.module not in embedded \
                and not _is_under(imp.module, "fmu_src"):
            problems.append(f"{where}: only fmu_src/ imports {top}")
        if top == "fmpy" and not (_is_under(imp.module, "cosim")
                                  or _is_under(imp.module, "fmu_src.packaging")):
            problems.append(f"{where}: only cosim/ and fmu_src/packaging import fmpy")
        if top == "fmpy" and _is_under(imp.module, "cosim.studies"):
            problems.append(f"{where}: the studies reach the FMU through cosim.plant")
        if _is_under(imp.module, "controllers") and top not in STDLIB | {"furuta_model",
                                                                           "controllers"} \
                and not (imp.module in DESIGN_IMPORTERS and top in DESIGN_PACKAGES):
            problems.append(f"{where}: controllers/ imports only furuta_model and the "
                            f"standard library")
        if top == "scipy" and not any(_is_under(imp.module, m) for m in SCIPY_IMPORTERS):
            problems.append(f"{where}: only {', '.join(SCIPY_IMPORTERS)} import scipy")
        if _is_under(imp.module, "furuta_fmi") and top in ("furuta_model", "furuta_fmus",
                                                             "controllers"):
            problems.append(f"{where}: the FMI framework imports no model")
        if top == "furuta_fmus" and not _may_read_tables(imp.module, embedded):
            problems.append(f"{where}: the variable tables are read by the slaves, the "
                            f"build and cosim.variables only")
    return problems


def _may_read_tables(module: str, embedded: set) -> bool:
    if _is_under(module, "furuta_model") or _is_under(module, "controllers") \
            or _is_under(module, "furuta_fmi"):
        return False
    return (module in embedded or _is_under(module, "fmu_src.packaging")
            or module == "cosim.variables")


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
                called = node.func.attr if isinstance(node.func, ast.Attribute) else \
                    getattr(node.func, "id", "")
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
                return path[path.index(nxt):] + [nxt]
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
    for name in ("cosim.cli", "cosim.plant", "cosim.studies.sweep.execute",
                 "cosim.studies.report.runs", "controllers.smc", "furuta_model.dynamics",
                 "furuta_pendulum_slave", "fmu_src.packaging.build",
                 "fmu_src.packaging.crosscheck.check", "furuta_fmi.fmi2",
                 "furuta_fmus.FurutaPendulum.variables"):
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
    long = {m: n for m, p in names.items()
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > 400
            and not _is_under(m, "controllers")}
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
        assert len(paragraphs) > 1 and paragraphs[1].startswith("May import"), \
            f"{name}: its docstring does not say, second, what it may import"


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
    "fmu_src/framework/__init__.py": "",
    "fmu_src/framework/fmi2.py": "import pythonfmu\nfrom furuta_model import dynamics\n",
    "fmu_src/models/__init__.py": "from furuta_fmi import AUTHOR\n",
    "cosim/master.py": "from furuta_fmus.FurutaPendulum import TABLE\n",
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
        "cosim.master (line 1) imports furuta_fmus.FurutaPendulum: the variable tables",
    ]
    for start in expected:
        assert sum(p.startswith(start) for p in problems) == 1, (start, problems)
    assert len(problems) == len(expected), problems


def test_checker_finds_a_cycle_through_a_local_import(tmp_path):
    names, imports = read_imports(_tree(tmp_path, BROKEN))
    cycle = find_cycle(names, imports)
    assert cycle is not None and cycle[0] == cycle[-1]
    assert set(cycle) == {"cosim.studies.sweep", "cosim.studies.sweep.run",
                          "cosim.studies.sweep.plugin"}


def test_checker_passes_a_tree_without_cycles(tmp_path):
    # the two cycles of BROKEN cut: plugin -> sweep, and build <-> furuta_model
    files = {**BROKEN, "cosim/studies/sweep/plugin.py": "import fmpy.util\n",
             "fmu_src/packaging/build.py": "import pythonfmu\nimport fmpy\n"}
    names, imports = read_imports(_tree(tmp_path, files))
    assert find_cycle(names, imports) is None


def test_list_checker_reports_each_way_of_listing_the_variables(tmp_path):
    variables = frozenset({"theta1", "theta2", "omega1", "m2"})
    files = {
        "cosim/__init__.py": "",
        "cosim/ports.py": ('NAMES = ("theta1", "theta2", "omega1")\n'
                           'UNITS = {"theta1": "rad", "theta2": "rad", "m2": "kg"}\n'
                           'def f(n):\n    return f"{n}_0"\n'
                           'def g(slave, v):\n    slave.register_variable(v)\n'),
        "cosim/reader.py": 'def h(frame):\n    return frame["theta1"], ("theta2", "x", "y")\n',
        "controllers/__init__.py": 'STATE = ("theta1", "theta2", "omega1")\n',
        "fmu_src/__init__.py": "",
        "fmu_src/models/__init__.py": 'ALL = ["theta1", "theta2", "omega1"]\n',
    }
    names, _ = read_imports(_tree(tmp_path, files))
    problems = list_violations(names, variables)
    assert sorted(problems) == sorted([
        "cosim.ports (line 1) lists the FMU variables omega1, theta1, theta2",
        "cosim.ports (line 2) lists the FMU variables m2, theta1, theta2",
        "cosim.ports (line 4) makes FMU variable names: f'{n}_0'",
        "cosim.ports (line 6) registers an FMU variable (register_variable)",
    ]), problems


# -- a controller's design imports numpy and scipy inside its functions only ------

def _outside_functions(tree: ast.AST):
    """Every node of ``tree`` that is not inside a function (module level, class bodies,
    if/try blocks at the top)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        stack += [c for c in ast.iter_child_nodes(node)
                  if not isinstance(c, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))]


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
            problems += [f"{module} (line {node.lineno}) imports {t} outside a function: "
                         f"a controller's design imports it in its design function"
                         for t in targets if _top(t) in DESIGN_PACKAGES]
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
        "controllers/lqr.py": ("import numpy\nif True:\n    from scipy import linalg\n"
                               "def design():\n    import scipy.linalg\n"
                               "class C:\n    import numpy as np\n"
                               "    def f(self):\n        from numpy import zeros\n"),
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
        "cosim.identification.fit, fmu_src.packaging.crosscheck import scipy"]
    assert not [p for p in problems if p.startswith("controllers.lqr")]
