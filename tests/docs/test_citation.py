"""CITATION.cff names the version that pyproject sets and the date the CHANGELOG gives it.

The version is written once (pyproject.toml); the citation file repeats it because
the Citation File Format has no way to read it from elsewhere, so this test keeps
the copy from drifting.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _field(text: str, name: str) -> str:
    match = re.search(rf'^{name}: "?([^"\n]+)"?$', text, re.M)
    assert match, f"CITATION.cff has no top-level {name}"
    return match.group(1)


def test_the_citation_names_pyprojects_version_and_its_changelog_date():
    version = re.search(r'^version = "([^"]+)"', (ROOT / "pyproject.toml").read_text(), re.M).group(
        1
    )
    citation = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    assert _field(citation, "version") == version
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    date = re.search(rf"^## \[{re.escape(version)}\] - (\d{{4}}-\d{{2}}-\d{{2}})$", changelog, re.M)
    assert date, f"the CHANGELOG has no dated section for {version}"
    assert _field(citation, "date-released") == date.group(1)
