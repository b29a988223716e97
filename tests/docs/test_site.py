"""The documentation site builds strictly, and its generated pages follow the code."""

from __future__ import annotations

import argparse
import html
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

DOCS = ROOT / "docs"


def _pages(site):
    return sorted(p for p in site.rglob("*.html") if p.name != "404.html")


def test_every_page_of_the_nav_is_built(built_site):
    nav = re.findall(r":\s*([\w/.-]+\.md)\s*$", (ROOT / "mkdocs.yml").read_text(), re.M)
    assert nav, "mkdocs.yml has no nav"
    for page in nav:
        assert (DOCS / page).is_file(), f"{page} is in the nav but not in docs/"
        assert (built_site / page.replace(".md", ".html")).is_file(), page
    # every page of docs/ is in the nav (mkdocs only warns about omitted files)
    on_disk = sorted(str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md"))
    assert sorted(nav) == on_disk


def test_the_cli_page_lists_every_flag_of_the_parser(built_site):
    from cosim.cli.parser import build_parser

    text = html.unescape((built_site / "usage" / "cli.html").read_text(encoding="utf-8"))
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, command in sub.choices.items():
        for action in command._actions:
            for flag in action.option_strings:
                if flag in ("-h", "--help"):
                    continue
                assert flag in text, f"python -m cosim {name} {flag} is not on the CLI page"
            if action.help and action.option_strings and action.option_strings[0] != "-h":
                words = " ".join(command._get_formatter()._expand_help(action).split())
                assert words in " ".join(text.split()), (name, action.option_strings, words)


def test_the_fmu_pages_show_every_variable_of_the_tables(built_site):
    import importlib

    for model in ("FurutaPendulum", "SmcAnnController"):
        text = html.unescape((built_site / "fmus" / f"{model}.html").read_text(encoding="utf-8"))
        table = importlib.import_module(f"furuta_fmus.{model}").TABLE
        for variable in table:
            assert f"<code>{variable.name}</code>" in text, (model, variable.name)
        assert (built_site / "images" / f"{model}-icon.png").read_bytes() == (
            ROOT / "fmu_src" / "embedded" / "furuta_fmus" / model / "icon.png"
        ).read_bytes()


def test_the_api_page_is_generated_from_the_docstrings(built_site):
    text = (built_site / "usage" / "api.html").read_text(encoding="utf-8")
    import cosim.api

    first_line = cosim.api.simulate.__doc__.strip().splitlines()[0]
    assert "Run" in first_line
    assert "doc-heading" in text and "simulate" in text


def test_the_changelog_page_is_the_changelog(built_site):
    text = (built_site / "changelog.html").read_text(encoding="utf-8")
    from importlib.metadata import version

    assert version("furuta-smc-ann") in text and "0.1.0" in text
    assert "--8&lt;--" not in text and "--8<--" not in text


def test_the_readme_links_reach_existing_files_and_anchors(built_site):
    """The README is outside the site, so mkdocs does not check its links: this does."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    assert links
    for link in links:
        assert not link.startswith(("http://", "https://")), f"README links out: {link}"
        path, _, anchor = link.partition("#")
        assert (ROOT / path).exists(), f"README links to a missing {path}"
        if anchor and path.startswith("docs/") and path.endswith(".md"):
            page = built_site / path.removeprefix("docs/").replace(".md", ".html")
            assert f'id="{anchor}"' in page.read_text(encoding="utf-8"), link
