"""Old spelling of the cross-check: ``python -m cosim.crosscheck`` still works.

The cross-check is a check of the FMU, not of the co-simulation, so it lives with
the build steps: :mod:`fmu_src.packaging.crosscheck` (``python -m
fmu_src.packaging.crosscheck``, ``make crosscheck``).  This module only forwards
to it, names and command line alike.
"""

import sys

from fmu_src.packaging.crosscheck import *  # noqa: F401,F403  (the old import path)
from fmu_src.packaging.crosscheck import __all__, main  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
