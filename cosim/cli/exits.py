"""The exit statuses of the command line (what each means: :mod:`cosim.cli`).

Imports nothing; every command module of :mod:`cosim.cli` returns these.
"""

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_DIVERGED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
