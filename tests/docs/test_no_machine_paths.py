"""The README and the docs name no path of the machine they were written on, nor "this machine".

A page states what the program does wherever it is installed: an interpreter path
such as ``/root/.pyenv/...``, a checkout under ``/work/...`` or ``/home/<user>/...``,
or "this 2-core machine" says where it was written, which no reader has.  The
sources are scanned (README, CHANGELOG, every page of ``docs/``, the FMUs' own
``readme.md``) and so is the built site, whose generated pages (the CLI, the FMU
pages) come from code rather than from a Markdown file.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: What names a particular machine: the home folders and checkouts of a build
#: machine, and phrases that speak of the machine the text was written on.
MACHINE_SPECIFIC = re.compile(
    r"/root/|/work/|/home/[\w.-]+/|/Users/[\w.-]+/"
    r"|\bthis (?:\d+-core |development |build )?machine\b"
    r"|\bthe (?:\d+-core )?(?:development|build) machine\b"
    r"|\bon the \d+-core machine\b",
    re.IGNORECASE,
)


def machine_specific(text: str) -> list[tuple[int, str]]:
    """(line number, matched text) of every machine-specific path or phrase in ``text``."""
    return [
        (number, m.group(0))
        for number, line in enumerate(text.splitlines(), 1)
        for m in MACHINE_SPECIFIC.finditer(line)
    ]


def sources(root: Path) -> list[Path]:
    """The Markdown a reader reads under ``root``: README, CHANGELOG, docs/, the FMUs' readmes."""
    found = [
        root / "README.md",
        root / "CHANGELOG.md",
        *sorted((root / "docs").rglob("*.md")),
        *sorted((root / "fmu_src" / "embedded" / "furuta_fmus").glob("*/readme.md")),
    ]
    return [p for p in found if p.is_file()]


def offences(root: Path) -> list[str]:
    return [
        f"{path.relative_to(root)}:{line}: {what}"
        for path in sources(root)
        for line, what in machine_specific(path.read_text(encoding="utf-8"))
    ]


def test_the_readme_and_the_docs_name_no_machine():
    assert len(sources(ROOT)) > 20
    assert offences(ROOT) == []


def test_the_built_site_names_no_machine(built_site):
    """The generated pages too (the hook writes them from the parser and the FMUs' tables)."""
    found = []
    for page in sorted(built_site.rglob("*.html")):
        text = html.unescape(re.sub(r"<[^>]+>", "", page.read_text(encoding="utf-8")))
        found += [
            f"{page.relative_to(built_site)}:{line}: {what}"
            for line, what in machine_specific(text)
        ]
    assert found == []


@pytest.mark.parametrize(
    "line",
    [
        "the build's libpython (here `/root/.pyenv/versions/3.11.7/lib/libpython3.11.so.1.0`)",
        "run from /work/main/build/FurutaPendulum.fmu",
        "see /home/alice/furuta/results",
        "on macOS, /Users/bob/furuta",
        "took 9 min on this 2-core machine",
        "measured on this machine",
        "on the 2-core development machine while other jobs ran",
        "on the 2-core machine (two measurements)",
    ],
)
def test_a_page_that_names_its_machine_fails(tmp_path, line):
    """The check on a copy of the tree with one page broken: it names the page and line."""
    (tmp_path / "docs" / "fmus").mkdir(parents=True)
    (tmp_path / "README.md").write_text("# Front door\n\nNothing particular.\n")
    (tmp_path / "docs" / "index.md").write_text("# Home\n\nInstalled anywhere.\n")
    assert offences(tmp_path) == []
    (tmp_path / "docs" / "fmus" / "page.md").write_text(f"# Page\n\ntext\n{line}\n")
    (found,) = offences(tmp_path)
    assert found.startswith("docs/fmus/page.md:4: ")


@pytest.mark.parametrize(
    "line",
    [
        "Debian's statically linked `/usr/bin/python3`",
        "the machine: a Furuta pendulum is a machine",
        "any machine with a shared CPython",
        "`build/native/FurutaPendulum.fmu` in `results/`",
    ],
)
def test_what_names_no_machine_passes(line):
    assert machine_specific(line) == []
