"""An FMU's own documentation: its model's readme as an HTML page, and its icon.

The page is the model folder's ``readme.md`` (``fmu_src/embedded/furuta_fmus/<Model>/``)
followed by the edition's variables from the variable table, rendered with
Python-Markdown; the documentation site's FMU pages show the same Markdown
(``docs/hooks.py`` calls :func:`model_markdown`), so the two cannot differ.
The icon is the model folder's committed ``icon.png`` (drawn by
``tools/draw_icons.py``).

Where FMI puts them:

=========  ==============================  ==============================
FMI        page                            icon
=========  ==============================  ==============================
2.0        ``documentation/_main.html``    ``model.png`` (archive root)
3.0        ``documentation/index.html``    ``terminalsAndIcons/icon.png``
=========  ==============================  ==============================

The page is self-contained (inline style, the icon by a relative path inside
the archive, no script, nothing fetched from the network) and its bytes
depend only on the sources, so the build stays reproducible.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

README, ICON_FILE = "readme.md", "icon.png"
#: The documentation page and the icon, per FMI version.
MAIN_PAGE = {2: "documentation/_main.html", 3: "documentation/index.html"}
ICON = {2: "model.png", 3: "terminalsAndIcons/icon.png"}

_STYLE = """
body { font-family: sans-serif; max-width: 50em; margin: 2em auto; padding: 0 1em;
       line-height: 1.45; color: #222; }
header { display: flex; align-items: center; gap: 1em; }
header img { width: 96px; height: 96px; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }
code, pre { background: #f4f4f4; }
pre { padding: 0.5em; overflow-x: auto; }
""".strip()


def _start(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return repr(value)


def variables_markdown(variables) -> str:
    """A Markdown table of ``variables`` (:class:`furuta_fmi.variables.Variable`), in order."""
    lines = [
        "| name | causality | variability | unit | start | description |",
        "|---|---|---|---|---|---|",
    ]
    for v in variables:
        cells = (
            f"`{v.name}`",
            v.causality,
            v.variability,
            v.unit,
            _start(v.start),
            v.description.replace("|", "\\|"),
        )
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def model_markdown(model_dir: Path, variables, heading: str = "Variables") -> str:
    """The readme of the model in ``model_dir`` followed by the table of ``variables``."""
    readme = (Path(model_dir) / README).read_text(encoding="utf-8").rstrip()
    return f"{readme}\n\n## {heading}\n\n{variables_markdown(variables)}\n"


def page_html(markdown_text: str, title: str, icon_src: str) -> str:
    """A self-contained HTML page of ``markdown_text``, headed by the icon at ``icon_src``."""
    import markdown

    body = markdown.markdown(
        markdown_text, extensions=["tables", "fenced_code"], output_format="html"
    )
    title = html.escape(title)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{title}</title>\n<style>\n{_STYLE}\n</style>\n</head>\n<body>\n"
        f'<header><img src="{html.escape(icon_src)}" alt="icon of {title}">'
        f"<span>FMU documentation</span></header>\n{body}\n</body>\n</html>\n"
    )


def documentation_members(
    model_dir: Path, variables, fmi_version: int, title: str
) -> dict[str, bytes]:
    """The archive members of an FMU's documentation: the readme, the page and the icon."""
    model_dir = Path(model_dir)
    page, icon = MAIN_PAGE[fmi_version], ICON[fmi_version]
    # The page sits in documentation/; the icon's path is relative to it.
    icon_src = "../" + icon
    text = model_markdown(model_dir, variables)
    return {
        f"documentation/{README}": (model_dir / README).read_bytes(),
        page: page_html(text, title, icon_src).encode("utf-8"),
        icon: (model_dir / ICON_FILE).read_bytes(),
    }


__all__ = [
    "ICON",
    "MAIN_PAGE",
    "documentation_members",
    "model_markdown",
    "page_html",
    "variables_markdown",
]
