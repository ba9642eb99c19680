"""rerun-sdk, the one module of the project that imports it: the logging API (``rr``),
the blueprint API (``rrb``), the sinks a recording goes to and the .rrd reader. Everything
else of :mod:`sitl.viewer` takes Rerun from here."""

from __future__ import annotations

import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader
from rerun.sinks import LogSinkLike

__all__ = ["LogSinkLike", "RrdReader", "rr", "rrb"]
