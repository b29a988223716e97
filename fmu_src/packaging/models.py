"""The model folders: found in the source tree, their editions, their generated slaves.

May import the standard library; :func:`load_slave` imports the embedded
packages (``furuta_fmi``, ``furuta_fmus``) of whichever tree is in use.

A model is a folder of the models package ``furuta_fmus``
(``fmu_src/embedded/furuta_fmus/<Model>/``, named by its model identifier) whose
``__init__.py`` declares, in :data:`DECLARATION` (a literal, read without
importing the folder, so that listing the editions imports no model), what the
build makes of it::

    BUILD = {
        "model": "PlantModel",                # the class of <Model>/model.py: its hooks
        "embeds": ("furuta_model",),          # packages its pythonfmu FMUs embed
        "pythonfmu": {2: ("co-simulation",),  # FMI version: interfaces offered
                      3: ("co-simulation", "model-exchange")},
        "native": {2: (...), 3: (...)},       # the native editions (none: {})
        "native_source": {...},               # what the native C is generated from
    }

Nothing else names a model: the build (:mod:`fmu_src.packaging.build`), the
packaging (pyproject's package data, :mod:`fmu_src.packaging.dist`) and the
tests find every folder that declares one.  The slave module of a pythonfmu
edition (``furuta_pendulum_slave``, ``furuta_pendulum_fmi3_slave``) is generated
from the declaration (:func:`slave_source`): the model's class and its FMI
version's adapter, nothing more.
"""

from __future__ import annotations

import ast
import re
import sys
import types
from dataclasses import dataclass
from pathlib import Path

#: The models package in the source tree, named as it installs.
MODELS = Path("fmu_src", "embedded", "furuta_fmus")
#: The name of the declaration in a model folder's ``__init__.py``.
DECLARATION = "BUILD"
#: Where in the build folder each kind of edition goes, by FMI version.
SUBFOLDERS = {
    ("pythonfmu", 2): "",
    ("pythonfmu", 3): "fmi3",
    ("native", 2): "native",
    ("native", 3): "native/fmi3",
}
_KEYS = {"model", "embeds", "pythonfmu", "native", "native_source"}
#: The interface names a declaration may use: furuta_fmi.variables.INTERFACES, written
#: here as this module may not import the embedded packages before the build stages them
#: (:func:`fmu_src.packaging.build.use_tree`); tests/packaging/test_models.py checks the two.
_INTERFACES = ("co-simulation", "model-exchange")


class ModelFolderError(ValueError):
    """A model folder's declaration is missing or says something the build cannot do."""


@dataclass(frozen=True)
class ModelFolder:
    """One model folder and what it declares (:data:`DECLARATION`)."""

    identifier: str  #: the folder's name = the model identifier = the FMU's name
    path: Path  #: the folder
    model_class: str  #: the class of ``model.py`` the slaves are made of
    embeds: tuple  #: packages the pythonfmu editions embed besides the framework
    pythonfmu: dict  #: FMI version -> interfaces
    native: dict  #: FMI version -> interfaces
    native_source: dict  #: what the native generator reads (:mod:`.native.generate`)


def _literal(path: Path, name: str):
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == name for t in node.targets
        ):
            try:
                return ast.literal_eval(node.value)
            except ValueError:
                raise ModelFolderError(
                    f"{path}: {name} must be a literal (it is read without importing the folder)"
                ) from None
    raise ModelFolderError(f"{path}: no {name} declares what the build makes of the model")


def _editions(path, kind, value) -> dict:
    if not isinstance(value, dict) or not all(v in (2, 3) for v in value):
        raise ModelFolderError(
            f"{path}: {DECLARATION}[{kind!r}] must map FMI versions (2, 3) to interfaces"
        )
    for version, interfaces in value.items():
        if not interfaces or not set(interfaces) <= set(_INTERFACES):
            raise ModelFolderError(
                f"{path}: {DECLARATION}[{kind!r}][{version}] must name "
                f"interfaces of {', '.join(_INTERFACES)}, got {interfaces!r}"
            )
    return {v: tuple(value[v]) for v in sorted(value)}


def read_folder(path: Path) -> ModelFolder:
    """The declaration of the model folder ``path``.

    Raises
    ------
    ModelFolderError
        If ``__init__.py`` declares none, or one the build cannot follow.
    """
    init = path / "__init__.py"
    spec = _literal(init, DECLARATION)
    if (
        not isinstance(spec, dict)
        or not {"model", "pythonfmu", "native"} <= set(spec)
        or not set(spec) <= _KEYS
    ):
        raise ModelFolderError(
            f"{init}: {DECLARATION} must be a dict with the keys model, "
            f"pythonfmu, native (and optionally embeds, native_source)"
        )
    folder = ModelFolder(
        path.name,
        path,
        spec["model"],
        tuple(spec.get("embeds", ())),
        _editions(init, "pythonfmu", spec["pythonfmu"]),
        _editions(init, "native", spec["native"]),
        dict(spec.get("native_source", {})),
    )
    if folder.native and not folder.native_source:
        raise ModelFolderError(f"{init}: native editions need {DECLARATION}['native_source']")
    return folder


def model_folders(root: Path) -> list[ModelFolder]:
    """Every model folder of the source tree ``root`` (a package folder of the models
    package), by name."""
    base = Path(root) / MODELS
    return [
        read_folder(p)
        for p in sorted(base.iterdir())
        if p.is_dir() and (p / "__init__.py").is_file()
    ]


# -- the generated slaves ------------------------------------------------------------


def slave_module(model: str, fmi_version: int) -> str:
    """The slave module's name: project-unique, because pythonfmu loads it into its
    host's ``sys.modules`` by that name (``FurutaPendulum``, 3: ``furuta_pendulum_fmi3_slave``)."""
    snake = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", model).lower()
    return f"{snake}_slave" if fmi_version == 2 else f"{snake}_fmi3_slave"


_SLAVE = {
    2: '''"""pythonfmu slave of {model} (FMI 2.0), generated by fmu_src.packaging.models.

The FMI 2.0 adapter of :mod:`furuta_fmi.fmi2` with the model's hooks
(:class:`furuta_fmus.{model}.model.{cls}`): no physics and no variable list here.
"""

from __future__ import annotations

from furuta_fmi.fmi2 import TableSlave, offset_find_class_decref
from furuta_fmus.{model}.model import {cls}

# pythonfmu 0.7 takes a reference from this module's dict per instance: see
# furuta_fmi.fmi2.offset_find_class_decref (runs with each execution of this code).
offset_find_class_decref(globals())


class {model}({cls}, TableSlave):
    """{description}"""


__all__ = ["{model}"]
''',
    3: '''"""pythonfmu3 slave of {model} (FMI 3.0), generated by fmu_src.packaging.models.

The FMI 3.0 adapter of :mod:`furuta_fmi.fmi3` with the model's hooks
(:class:`furuta_fmus.{model}.model.{cls}`): no physics and no variable list here.
"""

from __future__ import annotations

from pythonfmu3 import Fmi3Slave

from furuta_fmi.fmi3 import TableSlave3
from furuta_fmus.{model}.model import {cls}


# Fmi3Slave is named among the bases (TableSlave3 derives from it already):
# pythonfmu3 0.3.4's builder finds the slave class by a regular expression on
# this file's text, the first class statement whose bases name Fmi3Slave.
class {model}({cls}, TableSlave3, Fmi3Slave):
    """{description}"""


__all__ = ["{model}"]
''',
}


def slave_source(folder: ModelFolder, fmi_version: int) -> str:
    """The text of the slave module of ``folder``'s pythonfmu edition of ``fmi_version``."""
    return _SLAVE[fmi_version].format(
        model=folder.identifier,
        cls=folder.model_class,
        description=f"{folder.identifier}, FMI {fmi_version}.0",
    )


def write_slaves(root: Path, folder: Path) -> list[Path]:
    """Write the slave module of every pythonfmu edition of ``root``'s models into ``folder``."""
    written = []
    for model in model_folders(root):
        for version in model.pythonfmu:
            path = Path(folder) / f"{slave_module(model.identifier, version)}.py"
            path.write_text(slave_source(model, version), encoding="utf-8")
            written.append(path)
    return written


def load_slave(model: str, fmi_version: int = 2, root: Path | None = None):
    """The slave class of ``model``'s pythonfmu edition of ``fmi_version``, made in this
    process from the installed (or ``root``'s) model folder: the in-process backend's
    and the tests' way to run the code a pythonfmu FMU embeds.

    The module is registered in ``sys.modules`` under its slave name, as pythonfmu does.
    """
    name = slave_module(model, fmi_version)
    if name in sys.modules:
        return getattr(sys.modules[name], model)
    if root is None:
        import furuta_fmus

        path = Path(furuta_fmus.__file__).parent / model
    else:
        path = Path(root) / MODELS / model
    folder = read_folder(path)
    if fmi_version not in folder.pythonfmu:
        raise ModelFolderError(f"{model} has no pythonfmu edition of FMI {fmi_version}.0")
    module = types.ModuleType(name)
    module.__file__ = f"<{name}: generated from {model}>"
    exec(compile(slave_source(folder, fmi_version), module.__file__, "exec"), module.__dict__)
    sys.modules[name] = module
    return getattr(module, model)


__all__ = [
    "DECLARATION",
    "MODELS",
    "ModelFolder",
    "ModelFolderError",
    "SUBFOLDERS",
    "load_slave",
    "model_folders",
    "read_folder",
    "slave_module",
    "slave_source",
    "write_slaves",
]
