"""Build the project's FMUs: ``python -m fmu_src.packaging.build [--dest DIR] [--only NAME]``.

One pipeline for every edition (:func:`editions`), the FMI version its
parameter, fed by the model folders (``fmu_src/embedded/furuta_fmus/<Model>/``,
found by :func:`fmu_src.packaging.models.model_folders`): each declares its
editions, and no list here names a model.  Today's:

==============================  =======  ====================================
edition                         FMI      slave (generated from the folder)
==============================  =======  ====================================
``FurutaPendulum.fmu``          2.0 CS   ``furuta_pendulum_slave`` (pythonfmu)
``SmcAnnController.fmu``        2.0 CS   ``smc_ann_controller_slave``
``fmi3/FurutaPendulum.fmu``     3.0      ``furuta_pendulum_fmi3_slave``
                                CS + ME  (pythonfmu3)
``native/FurutaPendulum.fmu``   2.0      none: C generated from ``furuta_model``
                                CS + ME  (:mod:`fmu_src.packaging.native`)
``native/fmi3/FurutaPendulum``  3.0      the same
``.fmu``                        CS + ME
``native/SmcAnnController.fmu`` 2.0 CS   none: C generated from ``controllers.law``
``native/fmi3/SmcAnnController  3.0 CS   the same
.fmu``
==============================  =======  ====================================

Each FMU embeds its slave, the framework :mod:`furuta_fmi` (with the adapter
of its FMI version only), its own model folder as :mod:`furuta_fmus`, and the
packages the model needs (``furuta_model``; the controller also
``controllers``): standard library only, so the FMUs run in any Python 3.10+
that can load the exporter's binary.

The stages, in a temporary folder next to the target:

1. the exporter (pythonfmu or pythonfmu3) builds the archive, which is read
   into memory (:mod:`fmu_src.packaging.archive`); for a native edition,
   :func:`fmu_src.packaging.native.native_members` writes the modelDescription
   from the table, generates the C model and compiles it for every platform;
2. the steps change its members in order: the modelDescription completed
   from the table (units, dependencies, initial unknowns, exact start values:
   :mod:`~fmu_src.packaging.annotate`, :mod:`~fmu_src.packaging.complete_fmi3`), its
   date from the sources (:mod:`~fmu_src.packaging.generation_date`),
   every embedded module renamed per build (:mod:`~fmu_src.packaging.isolate`),
   the native loader in front of the linux binary
   (:mod:`~fmu_src.packaging.native_loader`), the model's readme, its HTML
   page and its icon (:mod:`~fmu_src.packaging.documentation`), and last the
   content-derived GUID or instantiation token;
3. the archive is written once, reproducibly, and renamed to the target: an
   interrupted build leaves no half-written FMU under the final name.
"""

from __future__ import annotations

import argparse
import importlib
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from cosim.distribution import one_line_for_missing_extras

from .annotate import annotate_model_description, exact_start_values, stamp_guid
from .archive import MODEL_DESCRIPTION, read_members, write_fmu
from .complete_fmi3 import complete_fmi3_model_description, stamp_content_token
from .documentation import documentation_members
from .generation_date import date_and_time, set_generation_date, source_epoch
from .isolate import isolate_modules
from .models import MODELS, SUBFOLDERS, ModelFolderError, model_folders, slave_module, write_slaves
from .native import native_members
from .native_loader import install_loader

ROOT = Path(__file__).resolve().parents[2]
#: The folder of what the FMUs embed in the source tree: each of its packages is
#: named as it installs (furuta_model, furuta_fmi, furuta_fmus).
EMBEDDED = Path("fmu_src", "embedded")
#: The embedded package that lives elsewhere (the controller FMU embeds it).
OTHER_PACKAGES = {"controllers": Path("controllers")}
#: The framework's modules that every FMU embeds; the adapter is added by FMI version.
FRAMEWORK_CORE = ("__init__.py", "lifecycle.py", "slave.py", "units.py", "variables.py")
ADAPTERS = {2: "fmi2.py", 3: "fmi3.py"}
#: What the framework itself imports (the time rule, furuta_model.grid): every
#: pythonfmu FMU embeds it, whatever its model folder declares.
FRAMEWORK_PACKAGES = ("furuta_model",)


def packages(root: Path = ROOT) -> dict[str, Path]:
    """Embedded packages of the source tree ``root`` by import name: their folder."""
    found = {
        p.name: EMBEDDED / p.name
        for p in sorted((root / EMBEDDED).iterdir())
        if (p / "__init__.py").is_file()
    }
    return {**found, **OTHER_PACKAGES}


@dataclass(frozen=True)
class Edition:
    """One FMU the pipeline builds."""

    model: str  #: model identifier = its folder in furuta_fmus and the FMU's name
    fmi_version: int  #: 2 or 3
    slave: str  #: slave module (generated into the staged tree); "" if native
    packages: tuple  #: embedded packages the model needs besides furuta_fmi and furuta_fmus
    subfolder: str  #: where in the build folder the FMU goes ("" for the top)
    interfaces: tuple  #: the FMI interfaces the FMU offers
    native: bool = False  #: C generated from the model (no slave, no Python at run time)

    @property
    def table(self):
        """The model's variable table (from the staged tree: :func:`use_tree`)."""
        return importlib.import_module(f"furuta_fmus.{self.model}").TABLE

    def target(self, dest: Path) -> Path:
        return Path(dest) / self.subfolder / f"{self.model}.fmu"

    @property
    def name(self) -> str:
        """How ``--only`` names the edition: its path under the build folder."""
        return str(Path(self.subfolder) / f"{self.model}.fmu")


def editions(root: Path = ROOT) -> tuple[Edition, ...]:
    """Every edition the model folders of ``root`` declare: per model, its pythonfmu
    editions, then its native ones, each by FMI version."""
    found = []
    for folder in model_folders(root):
        for version, interfaces in folder.pythonfmu.items():
            found.append(
                Edition(
                    folder.identifier,
                    version,
                    slave_module(folder.identifier, version),
                    folder.embeds,
                    SUBFOLDERS["pythonfmu", version],
                    interfaces,
                )
            )
        for version, interfaces in folder.native.items():
            found.append(
                Edition(
                    folder.identifier,
                    version,
                    "",
                    (),
                    SUBFOLDERS["native", version],
                    interfaces,
                    native=True,
                )
            )
    return tuple(found)


#: The editions of this checkout.
EDITIONS = editions()

#: pythonfmu's and pythonfmu3's options.  For FMI 3.0, needsCompletedIntegratorStep
#: and canHandleVariableCommunicationStepSize are given because pythonfmu3 0.3.4
#: otherwise writes the value of its last common option into them.
EXPORTER_OPTIONS = {
    2: dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True),
    3: dict(
        canGetAndSetFMUState=True,
        canSerializeFMUState=True,
        needsCompletedIntegratorStep=False,
        canHandleVariableCommunicationStepSize=True,
    ),
}


class BuildError(RuntimeError):
    """An FMU cannot be built as its edition says."""


# -- the sources ----------------------------------------------------------------


def _copy_py(src: Path, dst: Path, names=None) -> None:
    dst.mkdir(parents=True, exist_ok=True)
    for path in sorted(src.glob("*.py")):
        if names is None or path.name in names:
            shutil.copy2(path, dst / path.name)


def stage_tree(root: Path, folder: Path) -> Path:
    """Copy what the FMUs may embed from the source tree ``root`` into ``folder``, by import
    name, with the slave module of every pythonfmu edition (generated from its model folder).

    The build then imports the tables and slaves of ``root`` (:func:`use_tree`),
    not those installed.
    """
    for name, src in packages(root).items():
        _copy_py(root / src, folder / name)
        for sub in sorted(p for p in (root / src).iterdir() if (p / "__init__.py").is_file()):
            _copy_py(sub, folder / name / sub.name)
    write_slaves(root, folder)
    return folder


def use_tree(folder: Path) -> None:
    """Import the embedded packages from the staged ``folder``, whatever else is installed.

    Raises
    ------
    BuildError
        If one of them was imported already (from elsewhere).
    """
    names = (
        *(p.name for p in folder.iterdir() if (p / "__init__.py").is_file()),
        *(p.stem for p in folder.glob("*.py")),
    )
    loaded = sorted(n for n in names if n in sys.modules)
    if loaded:
        raise BuildError(f"{', '.join(loaded)} imported before the build staged its sources")
    sys.path.insert(0, str(folder))
    importlib.invalidate_caches()


def stage_sources(edition: Edition, tree: Path, folder: Path) -> list[Path]:
    """Copy what ``edition`` embeds from the staged ``tree`` into ``folder``; the paths to embed."""
    staged = []
    for name in dict.fromkeys((*FRAMEWORK_PACKAGES, *edition.packages)):
        shutil.copytree(tree / name, folder / name)
        staged.append(folder / name)
    _copy_py(
        tree / "furuta_fmi", folder / "furuta_fmi", (*FRAMEWORK_CORE, ADAPTERS[edition.fmi_version])
    )
    models = folder / "furuta_fmus"
    _copy_py(tree / "furuta_fmus", models, ("__init__.py",))
    shutil.copytree(tree / "furuta_fmus" / edition.model, models / edition.model)
    staged += [folder / "furuta_fmi", models]
    return staged


# -- the stages -------------------------------------------------------------------


def export(edition: Edition, tree: Path, folder: Path) -> dict[str, bytes]:
    """The exporter's archive of ``edition`` (built in ``folder``), as members."""
    if edition.fmi_version == 2:
        from pythonfmu import FmuBuilder
    else:
        from pythonfmu3 import FmuBuilder
    from furuta_fmi.slave import HookError  # the staged tree's (use_tree)

    staged = stage_sources(edition, tree, folder / "stage")
    try:
        importlib.import_module(edition.slave)  # makes the slave class: checks its hooks
    except HookError as exc:
        raise BuildError(f"{edition.name}: {exc}") from None
    built = Path(
        FmuBuilder.build_FMU(
            tree / f"{edition.slave}.py",
            dest=folder / "out",
            project_files=staged,
            **EXPORTER_OPTIONS[edition.fmi_version],
        )
    )
    if built.name != f"{edition.model}.fmu":
        raise BuildError(f"the exporter built {built.name}, expected {edition.model}.fmu")
    return read_members(built)


def complete_description(edition: Edition, members: dict[str, bytes]) -> dict[str, bytes]:
    """Step: the modelDescription's units, dependencies and initial unknowns, from the table."""
    from furuta_fmi.units import UNIT_DEFINITIONS

    table = edition.table
    xml = members[MODEL_DESCRIPTION]
    direct = table.direct_dependencies(edition.fmi_version, edition.interfaces)
    initial = table.initial_dependencies()
    if edition.fmi_version == 2:
        units = {v.name: v.unit for v in table.edition(2, edition.interfaces) if v.unit}
        xml = annotate_model_description(
            xml, units, UNIT_DEFINITIONS, direct, initial_dependencies=initial
        )
    else:
        xml = complete_fmi3_model_description(xml, direct, initial)
    starts = {
        v.name: v.start
        for v in table.edition(edition.fmi_version, edition.interfaces)
        if v.start is not None
    }
    xml = exact_start_values(xml, starts)
    return {**members, MODEL_DESCRIPTION: xml}


def date_description(members: dict[str, bytes], root: Path) -> dict[str, bytes]:
    """Step: a reproducible ``generationDateAndTime``
    (:mod:`~fmu_src.packaging.generation_date`)."""
    when = date_and_time(source_epoch(root))
    return {**members, MODEL_DESCRIPTION: set_generation_date(members[MODEL_DESCRIPTION], when)}


def add_documentation(edition: Edition, root: Path, members: dict[str, bytes]) -> dict[str, bytes]:
    """Step: the model's readme, its HTML page with the edition's variables, and the icon
    (:mod:`~fmu_src.packaging.documentation`: where FMI 2.0 and 3.0 put them)."""
    model_dir = root / MODELS / edition.model
    variables = edition.table.edition(edition.fmi_version, edition.interfaces)
    return {
        **members,
        **documentation_members(model_dir, variables, edition.fmi_version, edition.model),
    }


def build(edition: Edition, dest: Path, tree: Path, root: Path = ROOT) -> Path:
    """Build the FMU of ``edition`` under the folder ``dest``; return its path.

    ``tree`` is the staged source tree of ``root`` (:func:`stage_tree`), in
    use (:func:`use_tree`).
    """
    target = edition.target(dest)
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent, prefix=".build-") as tmp:
        if edition.native:
            members = native_members(edition.table, edition.fmi_version, root, edition.interfaces)
            members = date_description(members, root)
        else:
            members = export(edition, tree, Path(tmp))
            members = complete_description(edition, members)
            members = date_description(members, root)
            members = isolate_modules(members)
            members = install_loader(members, edition.model, fmi=edition.fmi_version)
        members = add_documentation(edition, root, members)
        stamp = stamp_guid if edition.fmi_version == 2 else stamp_content_token
        write_fmu(stamp(members), target)
    return target


def build_editions(dest: Path, names=None, root: Path = ROOT) -> list[Path]:
    """Build the editions named ``names`` (default all) from the source tree ``root``."""
    known = editions(root)
    unknown = sorted(set(names or ()) - {e.name for e in known})
    if unknown:
        raise BuildError(
            f"no edition {unknown[0]!r} in {root}; known: {', '.join(e.name for e in known)}"
        )
    with tempfile.TemporaryDirectory(prefix="fmu-sources-") as tmp:
        tree = stage_tree(root, Path(tmp))
        use_tree(tree)
        return [build(e, dest, tree, root) for e in known if not names or e.name in names]


@one_line_for_missing_extras
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--dest", type=Path, default=Path("build"), help="output folder (default: build)"
    )
    parser.add_argument(
        "--only",
        action="append",
        metavar="NAME",
        help="build only this FMU, by its path under the output folder "
        f"(repeatable; default: all; this checkout's: "
        f"{', '.join(e.name for e in EDITIONS)})",
    )
    parser.add_argument(
        "--root",
        type=Path,
        default=ROOT,
        help="the source tree to build from (default: this checkout)",
    )
    args = parser.parse_args(argv)
    root = args.root.resolve()
    try:
        known = editions(root)
        unknown = sorted(set(args.only or ()) - {e.name for e in known})
        if unknown:
            parser.error(
                f"--only: no edition {unknown[0]!r}; known: {', '.join(e.name for e in known)}"
            )
        built = build_editions(args.dest, args.only, root)
    except (BuildError, ModelFolderError) as exc:
        parser.exit(1, f"{parser.prog}: error: {exc}\n")
    for path in built:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
