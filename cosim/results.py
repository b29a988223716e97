"""Result files: CSV in the FMI cross-check convention, written atomically.

Convention: a header of quoted variable names, time first, then one row per
communication point of plain numbers (shortest round-trip representation,
so a file read back gives the same doubles); an empty field is a value that
was not computed (the controller columns of a divergence row).
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import pandas as pd


class ResultFileError(OSError):
    """A result file cannot be written where it was asked for."""


def check_writable(path: Path) -> Path:
    """Fail early, before a run, if ``path`` cannot be written (its folder is created)."""
    path = Path(path)
    if path.is_dir():
        raise ResultFileError(f"output path {path} is a folder, not a file")
    if path.is_symlink() or (path.exists() and not path.is_file()):
        # The atomic rename would replace a link or a device node by a file.
        raise ResultFileError(f"output path {path} exists and is not a regular file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # A real probe: access() does not tell for root, read-only mounts or /proc.
        fd, probe = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ResultFileError(f"cannot write into the folder of {path}: "
                              f"{exc.strerror or exc}") from exc
    return path


@contextmanager
def atomic_open(path, mode: str = "w", **open_kwargs):
    """Open a temporary file beside ``path``; on success it replaces ``path``.

    A reader never sees a half-written file, and an error (or Ctrl-C) leaves
    ``path`` as it was.  The file gets the mode ``open()`` would give it.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode, **open_kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_csv(frame: pd.DataFrame, path) -> Path:
    """Write ``frame`` to ``path`` atomically (:func:`atomic_open`)."""
    path = check_writable(Path(path))
    with atomic_open(path, newline="") as f:
        f.write(",".join(f'"{c}"' for c in frame.columns) + "\n")
        frame.to_csv(f, header=False, index=False, na_rep="", lineterminator="\n")
    return path


def save_figure(fig, path) -> Path:
    """Save a matplotlib figure as PNG atomically and close it."""
    import matplotlib.pyplot as plt

    try:
        with atomic_open(path, "wb") as f:
            fig.savefig(f, format="png", dpi=110)
    finally:
        plt.close(fig)
    return Path(path)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
