"""Progress bar with an ETA on stderr for long batches of runs (sweeps, the report).

A thin wrapper around :mod:`tqdm`: on a terminal the bar redraws in place
twice a second; when stderr is a file or a pipe (``make report > log``) it
prints a plain line at most every :data:`PIPE_INTERVAL` seconds, so logs stay
readable.
"""

from __future__ import annotations

import sys

#: Seconds between two progress lines when stderr is not a terminal.
PIPE_INTERVAL = 10.0
#: Seconds between two redraws on a terminal.
TTY_INTERVAL = 0.5


class Progress:
    """Count finished runs out of ``total`` and show rate and ETA on stderr.

    Parameters
    ----------
    total : int
        Number of runs to do (those skipped by ``--resume`` not included).
    label : str
        Text in front of the bar.
    enabled : bool
        False shows nothing (the counts are still kept).
    """

    def __init__(self, total: int, label: str = "sweep", enabled: bool = True):
        self.total = total
        self.done = 0
        self.stabilized = 0
        self._bar = None
        if enabled and total > 0:
            from tqdm import tqdm

            tty = sys.stderr.isatty()
            self._bar = tqdm(
                total=total,
                desc=label,
                unit="run",
                file=sys.stderr,
                mininterval=TTY_INTERVAL if tty else PIPE_INTERVAL,
                maxinterval=PIPE_INTERVAL,
                ascii=not tty,
                dynamic_ncols=tty,
                smoothing=0.1,
            )

    def update(self, n: int = 1, stabilized: int = 0) -> None:
        """Count ``n`` more finished runs, ``stabilized`` of which stabilised."""
        self.done += n
        self.stabilized += stabilized
        if self._bar is not None:
            self._bar.set_postfix_str(f"stabilized {self.stabilized}/{self.done}", refresh=False)
            self._bar.update(n)

    def close(self) -> None:
        """Draw the final state and release the bar."""
        if self._bar is not None:
            bar, self._bar = self._bar, None
            bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
