"""Result files: CSV in the FMI cross-check convention, written atomically.

Convention: a header of quoted variable names, time first, then one row per
communication point of plain numbers (shortest round-trip representation,
so a file read back gives the same doubles); an empty field is a value that
was not computed (the controller columns of a divergence row).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pandas as pd


class ResultFileError(OSError):
    """A result file cannot be written where it was asked for."""


def check_writable(path: Path) -> Path:
    """Fail early, before a run, if ``path`` cannot be written (its folder is created)."""
    path = Path(path)
    if path.is_dir():
        raise ResultFileError(f"output path {path} is a folder, not a file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResultFileError(f"cannot create the folder of {path}: {exc.strerror}") from exc
    if not os.access(path.parent, os.W_OK):
        raise ResultFileError(f"folder {path.parent} is not writable")
    return path


def write_csv(frame: pd.DataFrame, path) -> Path:
    """Write ``frame`` to ``path`` atomically: a temporary file, then a rename."""
    path = check_writable(Path(path))
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            f.write(",".join(f'"{c}"' for c in frame.columns) + "\n")
            frame.to_csv(f, header=False, index=False, na_rep="", lineterminator="\n")
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give what open() would
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def read_csv(path) -> pd.DataFrame:
    """Read a result CSV written by :func:`write_csv`."""
    return pd.read_csv(path)
