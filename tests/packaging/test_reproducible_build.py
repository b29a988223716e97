"""The build is reproducible and the modelDescriptions say the table's exact start values.

* Two builds of the same sources in two clones at different paths give the
  same bytes, FMU for FMU and for the SSP archive made of them (its SHA-256
  digest); no member holds the path of the clone that built it.
* ``generationDateAndTime`` comes from SOURCE_DATE_EPOCH, else the sources'
  last commit, else is left out: never the time of the build.
* Every ``start`` of every built modelDescription reads back (as a double) as
  the variable table's Python value, exactly: pythonfmu's ``%.16g`` does not
  (0.057499999999999996 is written 0.0575).
"""

from __future__ import annotations

import hashlib
import importlib
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from fmu_src.packaging.generation_date import date_and_time, set_generation_date, source_epoch

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build"
#: The built editions: (path under build/, FMI version, model of the table).
EDITIONS = (
    ("FurutaPendulum.fmu", 2, "FurutaPendulum"),
    ("SmcAnnController.fmu", 2, "SmcAnnController"),
    ("fmi3/FurutaPendulum.fmu", 3, "FurutaPendulum"),
    ("native/FurutaPendulum.fmu", 2, "FurutaPendulum"),
    ("native/fmi3/FurutaPendulum.fmu", 3, "FurutaPendulum"),
    ("native/SmcAnnController.fmu", 2, "SmcAnnController"),
    ("native/fmi3/SmcAnnController.fmu", 3, "SmcAnnController"),
)
TIMEOUT = 300  # safety net of one build [s]; a build takes a few seconds


def _clone(dest: Path) -> Path:
    """A copy of the sources the build and the system files read (no .git, no build/)."""
    for folder in ("fmu_src", "controllers", "cosim"):
        shutil.copytree(ROOT / folder, dest / folder, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def _build(tree: Path) -> dict[str, str]:
    """Build the FMUs and the SSP in ``tree`` as ``make fmu`` does; SHA-256 by relative path."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    env.pop("SOURCE_DATE_EPOCH", None)
    dest = tree / "build"
    for module in ("fmu_src.packaging.build", "cosim.system"):
        subprocess.run(
            [sys.executable, "-m", module, "--dest", str(dest)],
            cwd=tree,
            env=env,
            check=True,
            capture_output=True,
            timeout=TIMEOUT,
        )
    files = sorted([*dest.rglob("*.fmu"), *dest.rglob("*.ssp")])
    return {str(p.relative_to(dest)): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


@pytest.mark.slow
def test_two_clones_at_different_paths_build_identical_bytes(tmp_path):
    first = _clone(tmp_path / "a")
    second = _clone(tmp_path / "second-clone" / "deeper")
    digests = _build(first), _build(second)
    assert set(digests[0]) >= {e[0] for e in EDITIONS} | {"FurutaClosedLoop.ssp"}
    assert digests[0] == digests[1]
    for fmu in second.joinpath("build").rglob("*.fmu"):
        with zipfile.ZipFile(fmu) as z:
            for info in z.infolist():
                assert str(second).encode() not in z.read(info), (fmu, info.filename)


def test_source_date_epoch_pins_the_date(tmp_path):
    assert source_epoch(tmp_path, {"SOURCE_DATE_EPOCH": "1700000000"}) == 1700000000
    assert date_and_time(1700000000) == "2023-11-14T22:13:20Z"


def test_a_tree_outside_git_gets_no_date(tmp_path):
    assert source_epoch(tmp_path, {}) is None
    xml = b'<fmiModelDescription fmiVersion="2.0" generationDateAndTime="2026-01-01T00:00:00Z"/>'
    assert b"generationDateAndTime" not in set_generation_date(xml, None)


def test_a_git_tree_is_dated_by_its_last_commit(tmp_path):
    env = {
        **os.environ,
        "GIT_AUTHOR_DATE": "@1600000000 +0000",
        "GIT_COMMITTER_DATE": "@1600000000 +0000",
        "GIT_AUTHOR_NAME": "t",
        "GIT_AUTHOR_EMAIL": "t@example.org",
        "GIT_COMMITTER_NAME": "t",
        "GIT_COMMITTER_EMAIL": "t@example.org",
    }
    (tmp_path / "fmu_src").mkdir()
    (tmp_path / "fmu_src" / "x.py").write_text("")
    for cmd in (["init", "-q"], ["add", "."], ["commit", "-q", "-m", "x"]):
        subprocess.run(
            ["git", "-C", str(tmp_path), *cmd], check=True, env=env, capture_output=True, timeout=60
        )
    assert source_epoch(tmp_path, {}) == 1600000000


def _built_starts(path: Path, fmi_version: int) -> dict[str, str]:
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    if fmi_version == 2:
        return {
            v.get("name"): v[0].get("start")
            for v in root.iter("ScalarVariable")
            if v[0].get("start") is not None
        }
    return {
        v.get("name"): v.get("start")
        for v in root.find("ModelVariables")
        if v.get("start") is not None
    }


@pytest.mark.parametrize("edition", EDITIONS, ids=[e[0] for e in EDITIONS])
def test_every_start_value_reads_back_as_the_tables_value(edition):
    name, fmi_version, model = edition
    path = BUILD / name
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu'")
    table = importlib.import_module(f"furuta_fmus.{model}").TABLE
    expected = {
        v.name: v.start for v in table if v.start is not None and fmi_version in v.fmi_versions
    }
    written = _built_starts(path, fmi_version)
    assert set(written) == set(expected)
    for variable, text in written.items():
        value = expected[variable]
        parse = float if isinstance(value, float) else int
        assert parse(text) == value, (variable, text, value)


def test_the_controller_has_a_start_value_that_16_digits_lose():
    """The test above can fail: %.16g changes at least one of the tables' values."""
    table = importlib.import_module("furuta_fmus.SmcAnnController").TABLE
    floats = [v.start for v in table if isinstance(v.start, float)]
    assert any(float(f"{v:.16g}") != v for v in floats)
