"""An FMU in memory: read once from the exporter, changed by the build steps, written once.

The build steps (:mod:`fmu_src.packaging.build`) each take and return the
archive's members, ``{name: bytes}``; only :func:`write_fmu` touches the disk.
It writes reproducibly, so that the same sources give the same bytes: the
members in a fixed order (``modelDescription.xml`` first, then by name), one
fixed time stamp, fixed permissions and compression, and atomically (a
temporary file beside the target, renamed), with the mode a new file gets
under the umask.

Standard library only.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from pathlib import Path

MODEL_DESCRIPTION = "modelDescription.xml"
#: The time stamp of every member: the earliest a zip file can hold.
FIXED_DATE_TIME = (1980, 1, 1, 0, 0, 0)
#: Unix permissions of the members (executable: the shared libraries).
_FILE_MODE, _BINARY_MODE = 0o644, 0o755
_UNIX = 3  # ZipInfo.create_system of a Unix host


def read_members(path: Path) -> dict[str, bytes]:
    """Every member of the zip archive at ``path``, in archive order."""
    with zipfile.ZipFile(path) as z:
        return {info.filename: z.read(info) for info in z.infolist() if not info.is_dir()}


def member_order(names) -> list[str]:
    """``names`` in archive order: the modelDescription first, the rest sorted."""
    return sorted(names, key=lambda n: (n != MODEL_DESCRIPTION, n))


def umask_mode(mode: int = 0o666) -> int:
    """``mode`` under the process's umask: what ``open()`` gives a new file."""
    mask = os.umask(0)
    os.umask(mask)
    return mode & ~mask


def zip_bytes(members: dict[str, bytes], path: Path) -> None:
    """Write ``members`` into a new zip file at ``path``, reproducibly (module docstring)."""
    with zipfile.ZipFile(path, "w") as z:
        for name in member_order(members):
            info = zipfile.ZipInfo(name, date_time=FIXED_DATE_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = _UNIX
            binary = name.startswith("binaries/")
            info.external_attr = (_BINARY_MODE if binary else _FILE_MODE) << 16
            z.writestr(info, members[name])


def write_fmu(members: dict[str, bytes], path: Path) -> Path:
    """Write the archive ``members`` to ``path`` atomically and reproducibly; return ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        zip_bytes(members, Path(tmp))
        os.chmod(tmp, umask_mode())  # mkstemp makes 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


__all__ = [
    "FIXED_DATE_TIME",
    "MODEL_DESCRIPTION",
    "member_order",
    "read_members",
    "umask_mode",
    "write_fmu",
    "zip_bytes",
]
