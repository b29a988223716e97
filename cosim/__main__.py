"""``python -m cosim``: see :mod:`cosim.cli`.

Ctrl-C and SIGTERM are recorded from the first line (:mod:`cosim.interrupts`)
and raised where the master may stop, never inside an FMU; an interruption
before or after the command (imports, the last file written) ends the same
way: one line on stderr, exit status 130 (143 for SIGTERM).
"""

import sys

from cosim import interrupts

interrupts.install()
try:
    from .cli import main

    status = main()
    interrupts.check()
except KeyboardInterrupt as exc:
    print("interrupted", file=sys.stderr)
    status = interrupts.exit_status(exc)
sys.exit(status)
