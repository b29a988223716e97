"""Give the ecos and proxyfmu executables of the installed ecospy wheel their run bit.

ecospy's wheel ships its command-line tools as data files (into the environment's
``Scripts/`` folder and ``ecospy/binaries/``), and pip installs data files without
the execute permission, so ``ecos`` cannot be started as installed.  This sets
``u+x,g+x,o+x`` on every copy of the two Linux executables that the wheel's RECORD
lists.  Run by ``make`` after ``pip install``; does nothing if ecospy is absent.
"""

from __future__ import annotations

import os
import stat
import sys
from importlib import metadata

EXECUTABLES = ("ecos", "proxyfmu")  # the Linux builds; the .exe files are Windows'


def main() -> int:
    try:
        files = metadata.files("ecospy") or []
    except metadata.PackageNotFoundError:
        return 0
    for entry in files:
        if entry.name in EXECUTABLES:
            path = entry.locate()
            mode = os.stat(path).st_mode
            os.chmod(path, mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
            print(f"made executable: {os.path.normpath(path)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
