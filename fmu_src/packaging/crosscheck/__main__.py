"""``python -m fmu_src.packaging.crosscheck``: write and check the FMI cross-check bundle."""

import sys

from .cli import main

sys.exit(main())
