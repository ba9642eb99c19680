"""A campaign's progress on stderr: runs done of the total, failing, and the time left.

On a terminal one line is redrawn in place (``campaign joinup [######.....] 120/400 runs,
3 failing, 7 min 40 s left``); otherwise (a log file, a batch job) the same line is
written at most every :data:`LOG_INTERVAL_S` and when the last run is in, so a log of a
long campaign stays short.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

from sitl.runs import bar

#: Wall seconds between progress lines when stderr is not a terminal.
LOG_INTERVAL_S = 30.0


def duration_text(seconds: float) -> str:
    """``2 h 05 min``, ``7 min 40 s`` or ``12 s``: a wall time for people."""
    whole = max(round(seconds), 0)
    hours, rest = divmod(whole, 3600)
    minutes, secs = divmod(rest, 60)
    if hours:
        return f"{hours} h {minutes:02d} min"
    return f"{minutes} min {secs:02d} s" if minutes else f"{secs} s"


class CampaignProgress:
    """Called with (runs done, total, failing) as runs finish; see the module docstring.

    The pace is set by the runs flown in this invocation only: runs found done when a
    campaign resumes cost nothing and would make the estimate too short."""

    def __init__(self, name: str, stream: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.name = name
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._clock = clock
        self._start_s = clock()
        self._first_done: int | None = None
        self._last_log_s = -float("inf")
        self._drawn = 0

    def line(self, done: int, total: int, failed: int) -> str:
        """The progress text for ``done`` of ``total`` runs, ``failed`` of them failing."""
        if self._first_done is None:
            self._first_done, self._start_s = done, self._clock()
        flown = done - self._first_done
        text = f"campaign {self.name} {bar(done / total if total else 1.0)} {done}/{total} runs, {failed} failing"
        if done >= total:
            return text + ", done"
        if flown:
            return text + f", {duration_text((self._clock() - self._start_s) / flown * (total - done))} left"
        return text

    def __call__(self, done: int, total: int, failed: int) -> None:
        text = self.line(done, total, failed)
        if self.tty:
            self.stream.write("\r" + text.ljust(self._drawn))
            self._drawn = len(text)
        elif done >= total or self._clock() - self._last_log_s >= LOG_INTERVAL_S:
            self._last_log_s = self._clock()
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End the redrawn line, so what follows starts on its own."""
        if self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = 0
