"""The committed pages with generated blocks (``tools/docs_hooks.py``, ``make docs-pages``).

Each committed page is what the generator writes now; a stale page is found
(by the check, the site's hook and ``--check``), and writing repairs it.  The
CLI page is checked against the parser itself, the CSV table against the
headers of real runs of every built-in controller through the plant FMU, and
the quoted metrics table against what ``compare --preset demo`` prints.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
CLI_PAGE = DOCS / "usage" / "cli.md"
RESULTS_PAGE = DOCS / "usage" / "results.md"
#: The pages that must hold generated blocks: the CLI reference, the FMUs' own pages, the CSV.
GENERATED_PAGES = (
    CLI_PAGE,
    DOCS / "fmus" / "FurutaPendulum.md",
    DOCS / "fmus" / "SmcAnnController.md",
    RESULTS_PAGE,
)


HOOKS = ROOT / "tools" / "docs_hooks.py"


def _hooks():
    spec = importlib.util.spec_from_file_location("docs_hooks", HOOKS)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


hooks = _hooks()


def cosim(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "cosim", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


def _blocks(text: str) -> dict[str, str]:
    return {m.group("spec").strip(): m.group("body") for m in hooks._BLOCK.finditer(text)}


# -- the committed pages are the generator's ---------------------------------------------
# The generator stages the checkout's embedded sources before it imports them,
# which it cannot do in a process that imported them already (this one): it
# runs in a subprocess, as `make docs-pages` runs it.


def generator(*args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(HOOKS), *map(str, args)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_the_committed_pages_are_what_the_generator_writes():
    found = [p for p in DOCS.rglob("*.md") if hooks._BLOCK.search(p.read_text(encoding="utf-8"))]
    assert sorted(found) == sorted(GENERATED_PAGES)
    for page in GENERATED_PAGES:
        text = page.read_text(encoding="utf-8")
        assert "<!-- cli:" not in text and "<!-- fmu-doc" not in text  # no bare marker left
        for spec, body in _blocks(text).items():
            assert body.strip(), f"{page.name}: block {spec} is empty"
    p = generator("--check")
    assert p.returncode == 0 and p.stderr == "", f"run {hooks.WRITE_COMMAND}: {p.stderr}"


@pytest.fixture
def docs_copy(tmp_path):
    """A copy of docs/ to spoil."""
    shutil.copytree(DOCS, tmp_path / "docs")
    return tmp_path / "docs"


def test_a_stale_page_is_found_and_rewritten(docs_copy):
    page = docs_copy / "usage" / "cli.md"
    committed = page.read_text(encoding="utf-8")
    # A flag's row dropped from the run table, as a page left behind by a new flag.
    row = next(line for line in committed.splitlines() if line.startswith("| `--rtol` |"))
    page.write_text(committed.replace(row + "\n", ""), encoding="utf-8")
    other = docs_copy / "fmus" / "FurutaPendulum.md"
    other.write_text(
        other.read_text(encoding="utf-8").replace("tau_applied", "tau_out", 1), encoding="utf-8"
    )
    p = generator("--check", "--docs", docs_copy)
    assert p.returncode == 1
    assert p.stderr.splitlines() == [
        "stale: docs/fmus/FurutaPendulum.md (run make docs-pages)",
        "stale: docs/usage/cli.md (run make docs-pages)",
    ]
    p = generator("--write", "--docs", docs_copy)
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines() == ["wrote docs/fmus/FurutaPendulum.md", "wrote docs/usage/cli.md"]
    assert page.read_text(encoding="utf-8") == committed
    assert other.read_bytes() == (DOCS / "fmus" / "FurutaPendulum.md").read_bytes()
    assert generator("--check", "--docs", docs_copy).returncode == 0


def test_the_site_refuses_a_stale_page(docs_copy):
    """The MkDocs hook, as the site's build calls it, on a stale and on the committed page."""
    page = docs_copy / "usage" / "results.md"
    page.write_text(
        page.read_text(encoding="utf-8").replace("| `kappa` |", "| `k` |", 1), encoding="utf-8"
    )
    script = (
        "import importlib.util, sys\n"
        "from mkdocs.exceptions import PluginError\n"
        f"spec = importlib.util.spec_from_file_location('h', {str(HOOKS)!r})\n"
        "h = importlib.util.module_from_spec(spec); spec.loader.exec_module(h)\n"
        "class Page:\n"
        "    class file:\n"
        "        src_uri = 'usage/results.md'\n"
        f"good = open({str(RESULTS_PAGE)!r}).read()\n"
        "assert h.on_page_markdown(good, Page, None, None) == good\n"
        "try:\n"
        f"    h.on_page_markdown(open({str(page)!r}).read(), Page, None, None)\n"
        "except PluginError as exc:\n"
        "    print(exc)\n"
    )
    p = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == (
        "docs/usage/results.md: a generated block is out of date with "
        "the code; run `make docs-pages` and commit the page"
    )


def test_a_subcommand_without_a_section_gets_one(docs_copy):
    """As a new subcommand of the parser would: its section is added at the page's end."""
    page = docs_copy / "usage" / "cli.md"
    committed = page.read_text(encoding="utf-8")
    start = committed.rindex("\n## ")  # the last subcommand's section, wholly generated
    end = committed.index(hooks.END, start) + len(hooks.END) + 1
    assert end == len(committed)
    page.write_text(committed[: start + 1], encoding="utf-8")
    assert generator("--write", "--docs", docs_copy).returncode == 0
    assert page.read_text(encoding="utf-8") == committed


# -- the CLI page names every option of every subcommand -------------------------------------


def test_the_cli_page_names_every_option_of_every_subcommand():
    from cosim.cli.parser import build_parser, subcommands

    text = CLI_PAGE.read_text(encoding="utf-8")
    blocks = _blocks(text)
    parser = build_parser()
    commands = subcommands(parser)
    assert len(commands) >= 5
    table = blocks["cli-commands"]
    for action in parser._actions:  # python -m cosim's own options (--help aside)
        for flag in action.option_strings:
            assert flag in ("-h", "--help") or f"`{flag}`" in table, flag
    for name, command in commands.items():
        assert f"[`{name}`](#{name})" in table, name
        assert f"\n## {name}\n" in text, f"no section for python -m cosim {name}"
        body = blocks[f"cli {name}"]
        for action in command._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            for flag in action.option_strings:
                assert f"`{flag}`" in body, f"python -m cosim {name} {flag} is not on the page"
            if not action.option_strings:
                assert f"`{action.metavar or action.dest}`" in body, (name, action.dest)


# -- the CSV table matches the runs ------------------------------------------------------------


def _header_table() -> dict[str, list[str]]:
    body = _blocks(RESULTS_PAGE.read_text(encoding="utf-8"))["csv-columns"]
    rows = re.findall(r"^\| `([\w-]+)` \| `([\w,]+)` \|$", body, re.M)
    return {name: header.split(",") for name, header in rows}


def _column_table() -> dict[str, tuple[str, str]]:
    body = _blocks(RESULTS_PAGE.read_text(encoding="utf-8"))["csv-columns"]
    rows = re.findall(r"^\| `(\w+)` \| ([^|]*) \| [^|]*(?:\\\|[^|]*)* \| ([^|]+) \|$", body, re.M)
    return {name: (unit, owners) for name, unit, owners in rows}


def _csv_header(path: Path) -> list[str]:
    line = path.read_text(encoding="utf-8").splitlines()[0]
    assert all(f.startswith('"') and f.endswith('"') for f in line.split(","))
    return [f.strip('"') for f in line.split(",")]


def test_the_csv_table_is_the_header_of_a_run_of_each_built_in_controller(plant_fmu, tmp_path):
    from cosim.registry import BUILTINS

    headers = _header_table()
    columns = _column_table()
    assert sorted(headers) == sorted(BUILTINS)
    measured = [c for c, (_, owners) in columns.items() if "sensor" in owners]
    assert measured == ["theta1_meas", "theta2_meas"]
    for name in BUILTINS:
        out = tmp_path / f"{name}.csv"
        # 0.05 s: five steps, enough for a header and rows; exact angles (no sensor flag)
        p = cosim(
            "run",
            "--controller",
            name,
            "--t-end",
            "0.05",
            "--fmu",
            plant_fmu,
            "--out",
            out,
            cwd=tmp_path,
        )
        assert p.returncode == 0, p.stderr
        assert _csv_header(out) == headers[name], name
        for column in headers[name]:
            assert column in columns and columns[column][0].strip(), (name, column)
        # with a sensor model the measured angles follow
        out = tmp_path / f"{name}-encoders.csv"
        p = cosim(
            "run",
            "--controller",
            name,
            "--t-end",
            "0.05",
            "--encoder-counts",
            "2048",
            "--fmu",
            plant_fmu,
            "--out",
            out,
            cwd=tmp_path,
        )
        assert p.returncode == 0, p.stderr
        assert _csv_header(out) == headers[name] + measured, name


def test_no_page_lists_the_csv_columns_by_hand():
    """The old hand-written list of the SMC's columns is nowhere outside a generated block."""
    for page in (ROOT / "README.md", *DOCS.rglob("*.md")):
        text = hooks._BLOCK.sub("", page.read_text(encoding="utf-8"))
        assert "time theta1 theta2 omega1 omega2 tau" not in text, page.relative_to(ROOT)


# -- the quoted metrics table ----------------------------------------------------------------


def test_the_quoted_metrics_table_is_what_compare_prints(plant_fmu, tmp_path):
    text = RESULTS_PAGE.read_text(encoding="utf-8")
    section = text[text.index("## The metrics table") :]
    start = section.index("```text\n") + len("```text\n")
    quoted = section[start : section.index("\n```", start)]
    p = cosim(
        "compare", "--preset", "demo", "--fmu", plant_fmu, "--out-dir", tmp_path / "r", cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr
    assert quoted in p.stdout
    assert "settling th1 [s]" in quoted and "settling th2 [s]" in quoted
