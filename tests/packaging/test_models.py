"""The model folders' declarations (:mod:`fmu_src.packaging.models`) and their slaves.

Oracle: the committed folders (their editions are the build's), and small folders
that break the declaration, each refused by one message naming the problem.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from fmu_src.packaging import build
from fmu_src.packaging.models import (
    ModelFolderError,
    load_slave,
    model_folders,
    read_folder,
    slave_module,
    slave_source,
)

ROOT = Path(__file__).resolve().parents[2]


def _folder(tmp_path: Path, init: str) -> Path:
    folder = tmp_path / "Model"
    folder.mkdir()
    (folder / "__init__.py").write_text(init)
    return folder


def test_the_committed_folders_declare_the_shipped_editions():
    names = {e.name for e in build.EDITIONS}
    assert names == {
        "FurutaPendulum.fmu",
        "fmi3/FurutaPendulum.fmu",
        "native/FurutaPendulum.fmu",
        "native/fmi3/FurutaPendulum.fmu",
        "SmcAnnController.fmu",
        "native/SmcAnnController.fmu",
        "native/fmi3/SmcAnnController.fmu",
    }
    assert [m.identifier for m in model_folders(ROOT)] == ["FurutaPendulum", "SmcAnnController"]


def test_slave_module_names_are_the_exporters_module_names():
    assert slave_module("FurutaPendulum", 2) == "furuta_pendulum_slave"
    assert slave_module("FurutaPendulum", 3) == "furuta_pendulum_fmi3_slave"
    assert slave_module("SmcAnnController", 2) == "smc_ann_controller_slave"


def test_a_generated_slave_is_the_model_class_with_the_adapter():
    from furuta_fmi.fmi2 import TableSlave
    from furuta_fmus.FurutaPendulum.model import PlantModel

    cls = load_slave("FurutaPendulum", 2)
    assert cls.__name__ == "FurutaPendulum" and cls.__bases__ == (PlantModel, TableSlave)
    # pythonfmu3 finds the class by a class statement naming Fmi3Slave among its bases
    text = slave_source(read_folder(ROOT / build.MODELS / "FurutaPendulum"), 3)
    assert "class FurutaPendulum(PlantModel, TableSlave3, Fmi3Slave):" in text


@pytest.mark.parametrize(
    "init, message",
    [
        ('"""no declaration"""\n', r"__init__.py: no BUILD declares what the build makes"),
        ("BUILD = dict(model='M')\n", r"__init__.py: BUILD must be a literal"),
        ('BUILD = {"model": "M", "pythonfmu": {}}\n', r"must be a dict with the keys model"),
        (
            'BUILD = {"model": "M", "pythonfmu": {4: ("co-simulation",)}, "native": {}}\n',
            r"BUILD\['pythonfmu'\] must map FMI versions",
        ),
        (
            'BUILD = {"model": "M", "pythonfmu": {2: ("scheduled",)}, "native": {}}\n',
            r"BUILD\['pythonfmu'\]\[2\] must name interfaces",
        ),
        (
            'BUILD = {"model": "M", "pythonfmu": {}, "native": {2: ("co-simulation",)}}\n',
            r"native editions need BUILD\['native_source'\]",
        ),
    ],
)
def test_a_bad_declaration_is_one_message_naming_it(tmp_path, init, message):
    with pytest.raises(ModelFolderError, match=message):
        read_folder(_folder(tmp_path, init))


def test_a_slave_of_an_undeclared_version_is_refused():
    with pytest.raises(
        ModelFolderError, match="SmcAnnController has no pythonfmu edition of FMI 3.0"
    ):
        load_slave("SmcAnnController", 3)


def test_only_an_unknown_edition_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        build.main(["--only", "Nothing.fmu", "--dest", "unused"])
    assert exc.value.code == 2
    assert "--only: no edition 'Nothing.fmu'; known: FurutaPendulum.fmu" in capsys.readouterr().err


def test_the_declarations_interfaces_are_the_framework_s():
    """models.py keeps its own copy of the interface names (it may not import the embedded
    packages before the build stages them): the copy is furuta_fmi.variables.INTERFACES."""
    from furuta_fmi.variables import INTERFACES

    from fmu_src.packaging import models

    assert models._INTERFACES == INTERFACES
