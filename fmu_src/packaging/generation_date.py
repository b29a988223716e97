"""Build step: a reproducible ``generationDateAndTime`` in the modelDescription.

pythonfmu and pythonfmu3 write the time of the build, so two builds of the same
sources differ.  The date written instead is, in this order:

1. ``SOURCE_DATE_EPOCH`` if set (the reproducible-builds.org convention that
   distribution packagers set to pin every time stamp of a build);
2. else the time of the last git commit of the embedded sources (``fmu_src``
   and ``controllers``): the same checkout gives the same date wherever it is
   cloned, and the date still says how old the sources are (uncommitted
   changes do not move it: the date is that of the sources' last commit);
3. else (a tree outside git, an export tarball) no attribute at all: the
   attribute is optional in FMI 2.0 and 3.0, and no date is better than one
   that differs per build or pretends to know.

Standard library only.
"""

from __future__ import annotations

import os
import subprocess
from datetime import datetime, timezone
from pathlib import Path
from xml.etree import ElementTree as ET

ATTRIBUTE = "generationDateAndTime"
#: The folders whose last commit dates the FMUs (what they embed and how they are built).
SOURCE_FOLDERS = ("fmu_src", "controllers")


def source_epoch(root: Path, environ=None) -> int | None:
    """Seconds since the epoch that date a build of the tree ``root`` (module docstring)."""
    environ = os.environ if environ is None else environ
    pinned = environ.get("SOURCE_DATE_EPOCH", "").strip()
    if pinned:
        return int(pinned)
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "log", "-1", "--format=%ct", "--", *SOURCE_FOLDERS],
            capture_output=True,
            text=True,
            timeout=30,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return int(out) if out else None


def date_and_time(epoch: int | None) -> str | None:
    """``epoch`` as an xs:dateTime in UTC (``2026-01-31T12:00:00Z``); None for None."""
    if epoch is None:
        return None
    return datetime.fromtimestamp(epoch, timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def set_generation_date(xml: bytes, when: str | None) -> bytes:
    """``xml`` with ``generationDateAndTime`` set to ``when``, or removed for None."""
    root = ET.fromstring(xml)
    if when is None:
        root.attrib.pop(ATTRIBUTE, None)
    else:
        root.set(ATTRIBUTE, when)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


__all__ = ["ATTRIBUTE", "date_and_time", "set_generation_date", "source_epoch"]
