"""Result files: CSV in the FMI cross-check convention, written atomically.

Convention: a header of quoted variable names, time first, then one row per
communication point of plain numbers (shortest round-trip representation,
so a file read back gives the same doubles); an empty field is a value that
was not computed (the controller columns of a divergence row).

The bytes below the quoted header are those of pandas' ``DataFrame.to_csv``
(the reference since the first result files); :mod:`cosim.csv_format` makes
them without pandas, several times faster.  A table that is not all float64
and int64 columns goes through pandas itself.
"""

from __future__ import annotations

import itertools
import os
import tempfile
import zipfile
from contextlib import contextmanager
from pathlib import Path

from .csv_format import fast_body
from .interrupts import check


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
        raise ResultFileError(
            f"cannot write into the folder of {path}: {exc.strerror or exc}"
        ) from exc
    return path


@contextmanager
def atomic_path(path, suffix: str = ".tmp"):
    """A temporary path beside ``path`` that replaces ``path`` on success.

    For writers that take a file name (a movie writer, say).  A reader never
    sees a half-written file, and an error (or Ctrl-C) leaves ``path`` as it
    was.  The file gets the mode ``open()`` would give it.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


@contextmanager
def atomic_open(path, mode: str = "w", **open_kwargs):
    """Open a temporary file beside ``path``; on success it replaces ``path``.

    See :func:`atomic_path`; the data reach the disk (fsync) before the rename.
    """
    with atomic_path(path) as tmp:
        with open(tmp, mode, **open_kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())


def header_line(columns) -> str:
    """The header: each column name in double quotes, comma-separated, newline."""
    return ",".join(f'"{c}"' for c in columns) + "\n"


def format_rows(rows, n_columns: int):
    """The CSV body of ``rows`` (tuples of Python floats) in pieces, or None.

    None when a value is not a ``float``: pandas could type such a column
    otherwise (an int among floats is ``1.0`` there), so pandas must write it.
    """
    if set(map(type, itertools.chain.from_iterable(rows))) - {float}:
        return None
    return fast_body(rows, n_columns)


def _frame_body(frame):
    """The CSV body of ``frame`` exactly as pandas writes it, in pieces (module doc)."""
    if len(frame.columns) and all(str(t) in ("float64", "int64") for t in frame.dtypes):
        # Series.tolist gives the Python floats and ints of the same values.
        columns = [frame.iloc[:, i].tolist() for i in range(len(frame.columns))]
        return fast_body(list(zip(*columns)), len(columns))
    import io

    buffer = io.StringIO()
    frame.to_csv(buffer, header=False, index=False, na_rep="", lineterminator="\n")
    return [buffer.getvalue()]


def write_csv(frame, path) -> Path:
    """Write the pandas DataFrame ``frame`` to ``path`` atomically (:func:`atomic_open`)."""
    return _write_text(path, header_line(frame.columns), lambda: _frame_body(frame))


def write_rows(rows, columns, path) -> Path:
    """Write ``rows`` (tuples, one per line) under ``columns`` to ``path`` atomically.

    The same bytes as :func:`write_csv` of ``pandas.DataFrame(rows,
    columns=columns)``, without building the DataFrame (nor importing pandas
    when every value is a float).
    """

    def body():
        pieces = format_rows(rows, len(columns))
        if pieces is None:
            import pandas as pd

            pieces = _frame_body(pd.DataFrame(rows, columns=list(columns)))
        return pieces

    return _write_text(path, header_line(columns), body)


def _write_text(path, header: str, body) -> Path:
    path = check_writable(Path(path))
    with atomic_open(path, newline="") as f:
        f.write(header)
        for piece in body():
            check()  # Ctrl-C: atomic_open removes the temporary file, the path stays
            f.write(piece)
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


#: The time stamp of every member of an archive the master writes: the earliest a
#: zip file can hold (as fmu_src/packaging/archive.py gives the FMUs' members).
ZIP_DATE_TIME = (1980, 1, 1, 0, 0, 0)
_ZIP_MEMBER_MODE, _UNIX = 0o644, 3


def write_zip(members, path) -> Path:
    """Write the zip archive of ``members`` (``(name, bytes)`` pairs, in archive
    order) to ``path``, atomically and reproducibly: fixed time stamps,
    permissions and compression, so the same members give the same bytes.

    The FMUs' writer (``fmu_src.packaging.archive``) does the same; the master
    keeps its own dozen lines because it does not depend on the build pipeline
    (it runs FMUs built elsewhere).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path, suffix=".tmp") as tmp:
        with zipfile.ZipFile(tmp, "w") as z:
            for name, data in members:
                info = zipfile.ZipInfo(name, date_time=ZIP_DATE_TIME)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.create_system = _UNIX
                info.external_attr = _ZIP_MEMBER_MODE << 16
                z.writestr(info, data)
    return path


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`atomic_open`)."""
    with atomic_open(path, "wb") as f:
        f.write(data)
    return Path(path)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
