"""MkDocs hooks of the documentation site (``mkdocs.yml``: ``hooks``).

Markers in the pages are replaced by what the code says, so that the pages
cannot drift from it:

``<!-- cli: COMMAND -->``
    the flags of ``python -m cosim COMMAND``, rendered from
    :func:`cosim.cli.build_parser` (the parser the command line runs);
``<!-- fmu-doc: MODEL FMI_VERSION -->``
    the FMU's own documentation page: the model folder's ``readme.md`` and the
    variables of that FMI version, the Markdown that the build renders into
    every FMU's ``documentation/`` (:func:`fmu_src.packaging.documentation.model_markdown`);
``<!-- fmu-doc-variables: MODEL FMI_VERSION -->``
    only the variables of that FMI version.

Each model's committed icon is added to the site as ``images/<Model>-icon.png``.

The variable tables and the parser are imported from this checkout's
sources, staged as the FMU build stages them, whatever is installed.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_MARKER = re.compile(r"<!--\s*(cli|fmu-doc|fmu-doc-variables):\s*([^>]*?)\s*-->")
_staged: tempfile.TemporaryDirectory | None = None


def _use_checkout() -> None:
    global _staged
    if _staged is not None:
        return
    sys.path.insert(0, str(ROOT))
    from fmu_src.packaging.build import stage_tree, use_tree

    _staged = tempfile.TemporaryDirectory(prefix="docs-sources-")
    use_tree(stage_tree(ROOT, Path(_staged.name)))


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def _argument(action: argparse.Action) -> str:
    if action.nargs == 0:
        return ""
    if action.choices is not None and not isinstance(action.choices, dict):
        return "{" + ",".join(str(c) for c in action.choices) + "}"
    return action.metavar or action.dest.upper()


def cli_markdown(command: str) -> str:
    """The usage line and a table of the flags of ``python -m cosim COMMAND``."""
    _use_checkout()
    from cosim.cli.parser import build_parser

    parser = build_parser(command)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    if command not in sub.choices:
        raise KeyError(f"python -m cosim has no command {command!r}")
    cmd = sub.choices[command]
    formatter = cmd._get_formatter()
    usage = cmd.format_usage().strip().removeprefix("usage: ")
    rows = ["| flag | argument | meaning |", "|---|---|---|"]
    for action in cmd._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        flags = ", ".join(f"`{o}`" for o in action.option_strings) or f"`{action.metavar or action.dest}`"
        arg = _argument(action)
        help_text = formatter._expand_help(action) if action.help else ""
        rows.append(f"| {flags} | {'`' + _cell(arg) + '`' if arg else ''} | {_cell(help_text)} |")
    return f"```text\n{usage}\n```\n\n" + "\n".join(rows) + "\n"


def fmu_markdown(model: str, fmi_version: int) -> str:
    """The Markdown of an FMU's ``documentation/`` page, headings shifted one level down."""
    _use_checkout()
    import importlib

    from fmu_src.packaging.documentation import model_markdown

    table = importlib.import_module(f"furuta_fmus.{model}").TABLE
    text = model_markdown(ROOT / "fmu_src" / "models" / model, table.edition(fmi_version),
                          heading=f"Variables (FMI {fmi_version}.0)")
    # The readme's title is the page's; its sections become subsections.
    body = text.split("\n", 1)[1]
    return re.sub(r"^(#+) ", r"#\1 ", body, flags=re.M)


def fmu_variables_markdown(model: str, fmi_version: int) -> str:
    _use_checkout()
    import importlib

    from fmu_src.packaging.documentation import variables_markdown

    table = importlib.import_module(f"furuta_fmus.{model}").TABLE
    return (f"## Variables (FMI {fmi_version}.0)\n\n"
            f"{variables_markdown(table.edition(fmi_version))}\n")


def _replace(match: re.Match) -> str:
    kind, args = match.group(1), match.group(2).split()
    if kind == "cli":
        return cli_markdown(args[0])
    if kind == "fmu-doc-variables":
        return fmu_variables_markdown(args[0], int(args[1]))
    return fmu_markdown(args[0], int(args[1]))


def on_files(files, config):
    from mkdocs.structure.files import File

    for folder in sorted((ROOT / "fmu_src" / "models").iterdir()):
        icon = folder / "icon.png"
        if icon.is_file():
            files.append(File.generated(config, f"images/{folder.name}-icon.png",
                                        content=icon.read_bytes()))
    return files


def on_page_markdown(markdown: str, page, config, files) -> str:
    return _MARKER.sub(_replace, markdown)
