"""``formation run``: the bridge and the guidance as two processes talking MAVLink on
loopback, then the summary."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from sitl.mission import Mission
from sitl.summary import summarize

_PORT_WAIT_S = 120.0  # trimming many JSBSim aircraft takes a while before the bridge binds


class RunError(RuntimeError):
    """A run that could not complete (a process failed to start or died)."""


@dataclass(frozen=True)
class RunResult:
    """summary: the content of summary.json; bridge_rc, guide_rc: exit codes."""

    summary: dict
    bridge_rc: int
    guide_rc: int


def _command(*args: str) -> list[str]:
    return [sys.executable, "-m", "sitl.cli", *args]


def run_mission(
    mission: Mission,
    out_dir: Path,
    port: int = 0,
    mutes: tuple[str, ...] = (),
    extra_bridge_args: tuple[str, ...] = (),
) -> RunResult:
    """Fly ``mission`` with a bridge and a guidance process; write summary.json into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    port_file = out_dir / "bridge.port"
    port_file.unlink(missing_ok=True)
    for stale in ("truth.npz", "bridge.json", "guidance.npz", "guidance.json", "summary.json"):
        (out_dir / stale).unlink(missing_ok=True)
    env = dict(os.environ)
    env.setdefault("PYTHONUNBUFFERED", "1")
    wall_start = time.perf_counter()
    bridge = subprocess.Popen(
        _command("sitl", mission.path, "--out", str(out_dir), "--bind", f"127.0.0.1:{port}",
                 "--port-file", str(port_file), *extra_bridge_args),
        stdout=subprocess.DEVNULL, stderr=open(out_dir / "bridge.log", "w"), env=env,
    )
    guide = None
    try:
        deadline = time.monotonic() + _PORT_WAIT_S
        while not port_file.exists():
            if bridge.poll() is not None:
                raise RunError(f"the bridge exited with code {bridge.returncode} before binding; see {out_dir / 'bridge.log'}")
            if time.monotonic() > deadline:
                raise RunError(f"the bridge did not bind within {_PORT_WAIT_S:.0f} s")
            time.sleep(0.02)
        bound = int(port_file.read_text().strip())
        mute_args = [a for m in mutes for a in ("--mute", m)]
        guide = subprocess.Popen(
            _command("guide", mission.path, "--connect", f"udp:127.0.0.1:{bound}", "--out", str(out_dir), *mute_args),
            stdout=subprocess.DEVNULL, stderr=open(out_dir / "guidance.log", "w"), env=env,
        )
        while (guide_rc := guide.poll()) is None and bridge.poll() is None:
            time.sleep(0.05)
        if guide_rc is not None and guide_rc != 0:
            # the guidance failed: stop the bridge rather than let it time out tick by tick
            try:
                bridge.wait(timeout=5)
            except subprocess.TimeoutExpired:
                bridge.terminate()
        bridge_rc = bridge.wait()
        guide_rc = guide.wait(timeout=60)
    except BaseException:
        for process in (bridge, guide):
            if process is not None and process.poll() is None:
                process.kill()
                process.wait()
        raise
    wall_time_s = time.perf_counter() - wall_start
    if bridge_rc != 0:
        raise RunError(f"the bridge exited with code {bridge_rc}; see {out_dir / 'bridge.log'}")
    summary = summarize(mission, out_dir, wall_time_s=wall_time_s)
    summary["processes"] = {"bridge_rc": bridge_rc, "guidance_rc": guide_rc}
    if guide_rc != 0:
        summary["checks"]["contact"] = False
        summary["ok"] = False
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return RunResult(summary, bridge_rc, guide_rc)
