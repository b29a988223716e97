"""Every built FMU documents itself: its model's page with the variables, and an icon."""

from __future__ import annotations

import importlib
import zipfile
from pathlib import Path

import pytest

from fmu_src.packaging.build import EDITIONS

ROOT = Path(__file__).resolve().parents[2]
#: Where FMI 2.0 and 3.0 put an FMU's page and icon (the standards' paths).
PAGE_AND_ICON = {
    2: ("documentation/_main.html", "model.png"),
    3: ("documentation/index.html", "terminalsAndIcons/icon.png"),
}
#: Each built FMU (every edition of every model folder): its model, FMI version, page, icon.
FMUS = {e.name: (e.model, e.fmi_version, *PAGE_AND_ICON[e.fmi_version]) for e in EDITIONS}


def _built(name: str) -> Path:
    path = ROOT / "build" / name
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu' (make test does it)")
    return path


@pytest.mark.parametrize("name", FMUS)
def test_the_fmu_ships_its_page_readme_and_icon(name):
    model, version, page, icon = FMUS[name]
    folder = ROOT / "fmu_src" / "embedded" / "furuta_fmus" / model
    with zipfile.ZipFile(_built(name)) as archive:
        members = set(archive.namelist())
        assert {page, icon, "documentation/readme.md"} <= members, sorted(members)
        assert archive.read(icon) == (folder / "icon.png").read_bytes()
        assert archive.read("documentation/readme.md") == (folder / "readme.md").read_bytes()
        html = archive.read(page).decode("utf-8")
        assert archive.read(icon)[:8] == b"\x89PNG\r\n\x1a\n"
    assert f'src="../{icon}"' in html
    # the readme's sections and every variable of this edition, with its unit
    assert "<h2>Equations</h2>" in html or model != "FurutaPendulum"
    assert "<h2>Refusals</h2>" in html
    assert "Angular Position Control of Furuta Pendulum" in html
    table = importlib.import_module(f"furuta_fmus.{model}").TABLE
    interfaces = (
        ("co-simulation", "model-exchange")
        if "native" in name or version == 3
        else ("co-simulation",)
    )
    for variable in table.edition(version, interfaces):
        row = f"<td><code>{variable.name}</code></td>"
        assert row in html, (name, variable.name)
        if variable.unit:
            assert (
                f"{row}\n<td>{variable.causality}</td>\n<td>{variable.variability}</td>\n"
                f"<td>{variable.unit}</td>" in html
            ), (name, variable.name)
    assert "http://" not in html and "https://" not in html and "<script" not in html


@pytest.mark.parametrize("name", FMUS)
def test_fmpy_validate_stays_clean_with_the_documentation(name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(_built(name))) == []


def test_the_page_does_not_depend_on_anything_but_its_sources(tmp_path):
    from fmu_src.packaging.documentation import documentation_members

    table = importlib.import_module("furuta_fmus.FurutaPendulum").TABLE
    folder = ROOT / "fmu_src" / "embedded" / "furuta_fmus" / "FurutaPendulum"
    first = documentation_members(folder, table.edition(2), 2, "FurutaPendulum")
    again = documentation_members(folder, table.edition(2), 2, "FurutaPendulum")
    assert first == again
    assert set(first) == {"documentation/_main.html", "documentation/readme.md", "model.png"}
