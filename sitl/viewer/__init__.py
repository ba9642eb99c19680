"""Rerun: the logger that streams a run (a bridge observer), its per-tick store, where the
recording goes and the viewer process, how it looks and its default blueprint, and reading
an .rrd back (documented user API, docs/rerun.md). rerun-sdk is loaded by
:mod:`sitl.viewer.sdk` alone, when first used.
"""

from sitl.viewer.logger import RerunLogger
from sitl.viewer.output import DEFAULT_CONNECT_URL, RerunOutput, check_connect_url, has_display, viewer_listening
from sitl.viewer.reading import read_recording

__all__ = [
    "DEFAULT_CONNECT_URL",
    "RerunLogger",
    "RerunOutput",
    "check_connect_url",
    "has_display",
    "read_recording",
    "viewer_listening",
]
