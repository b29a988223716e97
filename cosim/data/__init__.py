"""The built FMUs and system files, found where they are: a clone's ``build/`` first, then
the package's own.

May import the standard library only.

In a clone, ``make fmu`` builds into ``build/`` beside the packages, and that folder is
looked in first, so that what ``make fmu`` built is what runs.  An installed wheel
carries the same files, in the same layout, as package data in this folder
(``make dist`` copies them here: :mod:`fmu_src.packaging.dist`), found with
:mod:`importlib.resources` from any working directory.  In a clone this folder holds
only this module.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

#: The folder above the packages: a clone's root, or an installation's site-packages.
_ABOVE = Path(__file__).resolve().parents[2]
#: The folder ``make fmu`` builds into, beside this package, whatever the working directory.
PROJECT_BUILD = _ABOVE / "build"
#: Where built files are looked for, in order: a clone's build/ (a clone has its
#: pyproject.toml above the packages; an installation has not), then this package.
ROOTS = ((PROJECT_BUILD,) if (_ABOVE / "pyproject.toml").is_file() else ()) + (
    Path(str(resources.files(__name__))),
)


def find(relative: str | Path) -> Path | None:
    """The first ``root / relative`` of :data:`ROOTS` that is a file, or None."""
    for root in ROOTS:
        path = root / relative
        if path.is_file():
            return path
    return None


__all__ = ["PROJECT_BUILD", "ROOTS", "find"]
