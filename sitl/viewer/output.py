"""Where a recording goes: an .rrd file, a running viewer over gRPC, a viewer started
for the run. Checks a viewer URL, finds and starts the ``rerun`` program, and opens the
sinks of a recording stream. Takes rerun-sdk from :mod:`sitl.viewer.sdk`.
"""

from __future__ import annotations

import logging
import os
import shutil
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

from sitl.viewer.sdk import load_rerun

log = logging.getLogger(__name__)

DEFAULT_VIEWER_PORT = 9876
DEFAULT_CONNECT_URL = f"rerun+http://127.0.0.1:{DEFAULT_VIEWER_PORT}/proxy"
_URL_SCHEMES = ("rerun", "rerun+http", "rerun+https")
#: Wall seconds to wait for a spawned viewer to listen.
SPAWN_TIMEOUT_S = 20.0


class RerunError(RuntimeError):
    """A Rerun output that cannot be set up (bad URL, no viewer executable, no display)."""


@dataclass(frozen=True)
class RerunOutput:
    """Where a run's recording goes: an .rrd file, a running viewer over gRPC, a viewer
    started for the run; any combination. ``connect_url`` is a Rerun gRPC proxy URL
    such as :data:`DEFAULT_CONNECT_URL`. Build ``rrd_path`` from text with
    :meth:`from_text` (or ``Path(...)``)."""

    rrd_path: Path | None = None
    connect_url: str | None = None
    spawn: bool = False

    def __post_init__(self) -> None:
        if self.rrd_path is not None and not isinstance(self.rrd_path, Path):
            raise TypeError(f"rrd_path must be a pathlib.Path or None, got {type(self.rrd_path).__name__}")
        if self.connect_url is not None:
            check_connect_url(self.connect_url)

    @classmethod
    def from_text(cls, rrd_path: str | os.PathLike[str] | None = None, connect_url: str | None = None,
                  spawn: bool = False) -> RerunOutput:
        """The output for an .rrd path given as text or any path-like (None for no file)."""
        return cls(None if rrd_path is None else Path(rrd_path), connect_url, spawn)

    @property
    def enabled(self) -> bool:
        """True when the recording goes anywhere."""
        return self.rrd_path is not None or self.connect_url is not None or self.spawn

    @property
    def live(self) -> bool:
        """True when the recording streams to a viewer (one given or one started)."""
        return self.connect_url is not None or self.spawn

    def sitl_args(self) -> tuple[str, ...]:
        """The ``formation sitl`` options that ask for this output."""
        args: list[str] = []
        if self.rrd_path is not None:
            args += ["--rrd", str(self.rrd_path)]
        if self.connect_url is not None:
            args += ["--connect", self.connect_url]
        if self.spawn:
            args.append("--spawn")
        return tuple(args)


def check_connect_url(url: str) -> str:
    """``url`` if it names a Rerun gRPC proxy (rerun[+http|+https]://HOST:PORT/proxy); else ValueError."""
    parsed = urlparse(url)
    if parsed.scheme not in _URL_SCHEMES or not parsed.hostname or parsed.path != "/proxy":
        raise ValueError(f"expected a Rerun gRPC URL like {DEFAULT_CONNECT_URL}, got {url!r}")
    return url


def _url_endpoint(url: str) -> tuple[str, int]:
    parsed = urlparse(url)
    default_port = 443 if parsed.scheme == "rerun+https" else DEFAULT_VIEWER_PORT
    return parsed.hostname or "127.0.0.1", parsed.port or default_port


def viewer_listening(url: str, timeout_s: float = 0.5) -> bool:
    """True if something accepts TCP connections at the URL's host and port (timeout in s)."""
    try:
        with socket.create_connection(_url_endpoint(url), timeout=timeout_s):
            return True
    except OSError:
        return False


def has_display() -> bool:
    """True where a viewer window can open (macOS, Windows, or an X11/Wayland session)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def rerun_executable() -> Path:
    """The ``rerun`` program that ships with rerun-sdk (next to this Python first, then PATH)."""
    beside = Path(sys.executable).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
    if beside.exists():
        return beside
    found = shutil.which("rerun")
    if found is None:
        raise RerunError("no `rerun` executable next to this Python or on PATH (it comes with rerun-sdk)")
    return Path(found)


def spawn_viewer(port: int = DEFAULT_VIEWER_PORT, timeout_s: float = SPAWN_TIMEOUT_S) -> str:
    """Start a Rerun viewer listening on 127.0.0.1:``port`` (or reuse one already there);
    returns its gRPC URL. Waits up to ``timeout_s`` seconds for it to listen. Unlike
    ``rr.spawn`` it binds loopback only. The viewer outlives the run."""
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    if viewer_listening(url):
        return url
    if not has_display():
        raise RerunError("no display to open a viewer on")
    subprocess.Popen(
        [str(rerun_executable()), "--bind", "127.0.0.1", "--port", str(port)],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True, env={**os.environ, "RERUN_APP_ONLY": "true"},
    )
    deadline = time.monotonic() + timeout_s
    while not viewer_listening(url, timeout_s=0.2):
        if time.monotonic() > deadline:
            raise RerunError(f"the viewer did not listen on 127.0.0.1:{port} within {timeout_s:g} s")
        time.sleep(0.1)
    return url


def open_sinks(output: RerunOutput) -> list[Any]:
    """The rerun-sdk sinks for ``output``: the file, then each viewer that listens (a
    spawned one first). A viewer that cannot be started or reached is skipped with a
    warning; with no sink left, one that discards everything."""
    rr = load_rerun()
    sinks: list[Any] = []
    if output.rrd_path is not None:
        output.rrd_path.parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(output.rrd_path)))
    urls = []
    if output.spawn:
        try:
            urls.append(spawn_viewer())
        except RerunError as err:
            log.warning("rerun: no viewer spawned: %s", err)
    if output.connect_url is not None:
        urls.append(output.connect_url)
    for url in dict.fromkeys(urls):
        # A gRPC sink to nobody blocks for seconds and then fails: check first.
        if viewer_listening(url):
            sinks.append(rr.GrpcSink(url))
        else:
            log.warning("rerun: no viewer listening at %s; not streaming to it", url)
    if not sinks:
        # Nothing to send to: keep the recording in memory and drop it.
        sinks.append(rr.FileSink(os.devnull))
    return sinks
