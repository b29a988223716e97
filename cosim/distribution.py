"""The installed distribution: its version, and which extra a missing module belongs to.

May import the standard library only.

Both are read back from the distribution's metadata, written once in
``pyproject.toml``: the version (:func:`version`) and the extras' requirements
(``[studies]``, ``[build]``, ``[docs]``, ``[test]``).  A command that needs a
module of an extra that is not installed says so in one line
(:func:`missing_extra_message`, :func:`require`), never with an import traceback;
every entry point wraps its ``main`` with :func:`one_line_for_missing_extras`.
"""

from __future__ import annotations

import functools
import importlib.util
import re
import sys
from importlib import metadata

#: The distribution's name (pyproject.toml's ``[project] name``).
DISTRIBUTION = "furuta-smc-ann"
#: Import names that are not their distribution's name.
_DISTRIBUTION_OF = {"PIL": "pillow", "distributed": "dask", "yaml": "pyyaml"}
_REQUIREMENT = re.compile(
    r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(\[[^\]]*\])?[^;]*"
    r"(?:;\s*extra\s*==\s*[\"']([A-Za-z0-9_-]+)[\"'])?"
)


class MissingExtraError(ImportError):
    """A module of an extra is not installed (the message names the extra)."""


def version() -> str:
    """The installed version (pyproject.toml's ``[project] version``)."""
    return metadata.version(DISTRIBUTION)


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


@functools.cache
def _extra_of_distribution() -> dict[str, str]:
    """``{canonical distribution name: extra}`` of every requirement of an extra."""
    try:
        requirements = metadata.requires(DISTRIBUTION) or []
    except metadata.PackageNotFoundError:
        return {}
    out = {}
    for line in requirements:
        m = _REQUIREMENT.match(line)
        if m and m.group(3) and _canonical(m.group(1)) != DISTRIBUTION:
            out.setdefault(_canonical(m.group(1)), m.group(3))
    return out


def extra_of(module: str) -> str | None:
    """The extra whose requirements provide the top-level ``module``, or None."""
    top = module.partition(".")[0]
    return _extra_of_distribution().get(_canonical(_DISTRIBUTION_OF.get(top, top)))


def install_hint(extra: str) -> str:
    return f"pip install '{DISTRIBUTION}[{extra}]'"


def missing_extra_message(exc: ModuleNotFoundError) -> str | None:
    """The one line for ``exc`` if its module belongs to an extra, else None."""
    if isinstance(exc, MissingExtraError):
        return str(exc)
    name = getattr(exc, "name", None) or ""
    extra = extra_of(name)
    if extra is None:
        return None
    return (
        f"this needs the [{extra}] extra ({name.partition('.')[0]} is not installed): "
        f"{install_hint(extra)}"
    )


def require(what: str, *modules: str) -> None:
    """Raise MissingExtraError unless every one of ``modules`` can be imported.

    ``what`` says what needs them ("compare's figure").  Nothing is imported:
    the check runs before any work, so that nothing is half-done.
    """
    for module in modules:
        if importlib.util.find_spec(module) is None:
            extra = extra_of(module) or "?"
            raise MissingExtraError(
                f"{what} needs the [{extra}] extra ({module} is not "
                f"installed): {install_hint(extra)}"
            )


def one_line_for_missing_extras(main):
    """``main`` with a missing module of an extra printed as one line, exit status 1."""

    @functools.wraps(main)
    def wrapped(*args, **kwargs):
        try:
            return main(*args, **kwargs)
        except ModuleNotFoundError as exc:
            message = missing_extra_message(exc)
            if message is None:
                raise
            print(f"error: {message}", file=sys.stderr)
            return 1

    return wrapped


__all__ = [
    "DISTRIBUTION",
    "MissingExtraError",
    "extra_of",
    "install_hint",
    "missing_extra_message",
    "one_line_for_missing_extras",
    "require",
    "version",
]
