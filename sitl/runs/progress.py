"""Run progress: the bridge process writes it, ``formation run`` shows it on a terminal.

:class:`ProgressFile` is a tick observer in the bridge process that rewrites a tiny file
(sim time and wall time since the first tick) a few times a second; :func:`read_progress`
reads it back; :class:`ProgressBar` draws one updating line when its stream is a terminal
and nothing otherwise.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from aircraft import VehicleState

#: Wall seconds between progress file updates.
WRITE_INTERVAL_S = 0.2
#: A run shorter than this (wall seconds) shows no bar at all.
SHOW_AFTER_S = 1.0
_BAR_WIDTH = 30


class ProgressFile:
    """Tick observer keeping ``path`` at "SIM_TIME_S WALL_S" (replaced atomically)."""

    def __init__(self, path: Path, interval_s: float = WRITE_INTERVAL_S) -> None:
        self.path = Path(path)
        self.interval_s = interval_s
        self._start_wall_s: float | None = None
        self._last_write_s = -float("inf")
        self._time_s = 0.0

    def on_tick(self, time_s: float, states: Sequence[VehicleState], failsafe: Sequence[bool]) -> None:
        now_s = time.monotonic()
        if self._start_wall_s is None:
            self._start_wall_s = now_s
        self._time_s = time_s
        if now_s - self._last_write_s >= self.interval_s:
            self._write(now_s)

    def on_event(self, time_s: float, vehicle: str, kind: str, text: str) -> None:
        pass

    def close(self) -> None:
        if self._start_wall_s is not None:
            self._write(time.monotonic())

    def _write(self, now_s: float) -> None:
        self._last_write_s = now_s
        wall_s = now_s - (self._start_wall_s or now_s)
        scratch = self.path.with_name(self.path.name + ".tmp")
        scratch.write_text(f"{self._time_s:.6f} {wall_s:.6f}\n")
        scratch.replace(self.path)  # a reader never sees half a line


def read_progress(path: Path) -> tuple[float, float] | None:
    """(sim_time_s, wall_s) from a progress file, or None if there is none yet."""
    try:
        sim_s, wall_s = (float(x) for x in Path(path).read_text().split())
    except (OSError, ValueError):
        return None
    return sim_s, wall_s


class ProgressBar:
    """One terminal line: ``[#####.....] 120.0 / 300.0 s sim  40%  95x real time``.

    Draws only when ``stream`` is a terminal and the run has lasted :data:`SHOW_AFTER_S`;
    :meth:`close` erases the line so the summary table prints on a clean one.
    """

    def __init__(self, duration_s: float, stream: TextIO | None = None, show_after_s: float = SHOW_AFTER_S) -> None:
        self.duration_s = duration_s
        self.stream = stream if stream is not None else sys.stdout
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.show_after_s = show_after_s
        self._start_s = time.monotonic()
        self._drawn = 0  # characters on the line now
        self._line = ""

    def __call__(self, sim_time_s: float, wall_s: float) -> None:
        """Show progress: ``sim_time_s`` simulated in ``wall_s`` of bridge wall time."""
        if not self.enabled or time.monotonic() - self._start_s < self.show_after_s:
            return
        line = format_progress(sim_time_s, self.duration_s, wall_s)
        if line == self._line:
            return
        self._line = line
        self.stream.write("\r" + line.ljust(self._drawn))
        self.stream.flush()
        self._drawn = len(line)

    def close(self) -> None:
        """Erase the line, if one was drawn."""
        if self._drawn:
            self.stream.write("\r" + " " * self._drawn + "\r")
            self.stream.flush()
            self._drawn = 0
            self._line = ""


def format_progress(sim_time_s: float, duration_s: float, wall_s: float) -> str:
    """The bar's text for ``sim_time_s`` of ``duration_s`` after ``wall_s`` wall seconds."""
    fraction = min(max(sim_time_s / duration_s, 0.0), 1.0) if duration_s > 0 else 1.0
    rate = f"{sim_time_s / wall_s:.1f}x real time" if wall_s > 0 else "-"
    return f"{bar(fraction)} {sim_time_s:7.1f} / {duration_s:.1f} s sim {100 * fraction:4.0f}%  {rate}"


def bar(fraction: float, width: int = _BAR_WIDTH) -> str:
    """``[####......]``: ``fraction`` (clipped to [0, 1]) of ``width`` filled."""
    filled = round(min(max(fraction, 0.0), 1.0) * width)
    return f"[{'#' * filled}{'.' * (width - filled)}]"
