"""``formation run``: the bridge and the guidance as two processes talking MAVLink on
loopback, then the summary. The bridge process logs the run to Rerun (docs/rerun.md).

Every run is signed (docs/security.md): with the key file given, the mission's
``[sitl] signing_key_file``, or else a fresh random passphrase written to
``RUN_FOLDER/signing.key`` (mode 0600), which a ground station may use to watch.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from guidance.guide import COULD_NOT_FLY_EXIT_CODE
from guidance.mission import Mission
from sitl.runs.progress import read_progress
from sitl.runs.summary import Processes, Summary, summarize
from sitl.viewer import RerunOutput

#: The recording's file name in a run folder when nothing else is asked for.
RRD_NAME = "run.rrd"
#: A copy of the mission file, so a run folder can be plotted on its own.
MISSION_COPY = "mission.toml"
PROGRESS_NAME = "progress"
#: Where `formation run` has the guidance write the UDP port it receives on.
GUIDANCE_PORT_NAME = "guidance.port"
#: The fresh signing key file of a run whose mission names none.
KEY_NAME = "signing.key"

_PORT_WAIT_S = 120.0  # trimming many JSBSim aircraft takes a while before the bridge binds


class RunError(RuntimeError):
    """A run that could not complete (a process failed to start or died)."""


@dataclass(frozen=True)
class RunResult:
    """summary: the content of summary.json; bridge_rc, guide_rc: exit codes; report: the
    summary as built (:class:`Summary`)."""

    summary: dict[str, Any]
    bridge_rc: int
    guide_rc: int
    report: Summary


def _command(*args: str) -> list[str]:
    return [sys.executable, "-m", "sitl.cli", *args]


def rerun_output(out_dir: Path, rerun: RerunOutput | bool | None) -> RerunOutput | None:
    """What ``run_mission(..., rerun=...)`` records: True means ``out_dir/run.rrd``."""
    if rerun is True:
        return RerunOutput(rrd_path=out_dir / RRD_NAME)
    if rerun is None or rerun is False or not rerun.enabled:
        return None
    return rerun


def prepare_folder(mission: Mission, out_dir: Path) -> None:
    """Clear what an earlier run left in ``out_dir`` and copy the mission file there."""
    out_dir.mkdir(parents=True, exist_ok=True)
    for stale in ("bridge.port", GUIDANCE_PORT_NAME, "truth.npz", "bridge.json", "guidance.npz", "guidance.json",
                  "summary.json", RRD_NAME, PROGRESS_NAME):
        (out_dir / stale).unlink(missing_ok=True)
    source = Path(mission.path)
    if source.is_file() and source.resolve() != (out_dir / MISSION_COPY).resolve():
        shutil.copyfile(source, out_dir / MISSION_COPY)


def write_fresh_key(path: Path) -> Path:
    """Write a fresh random passphrase (256 bits, hex) to ``path``, readable by its owner only."""
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(descriptor, "w") as file:
        os.fchmod(file.fileno(), 0o600)  # an older file keeps its mode through O_CREAT
        file.write(secrets.token_hex(32) + "\n")
    return path


def _key_args(mission: Mission, out_dir: Path, key_file: Path | None) -> tuple[str, ...]:
    """The ``--signing-key`` both processes get: the given file, none when the mission names
    one (each reads it from the mission), else a fresh one in the run folder."""
    if key_file is not None:
        return ("--signing-key", str(key_file))
    if mission.sitl.signing_key_file:
        return ()
    return ("--signing-key", str(write_fresh_key(out_dir / KEY_NAME)))


def _last_line(path: Path) -> str:
    """The last non-empty line of a process's log (its error message), or where to look."""
    lines = [line for line in path.read_text(errors="replace").splitlines() if line.strip()]
    return lines[-1] if lines else f"see {path}"


def _bound_port(bridge: subprocess.Popen[bytes], port_file: Path, log_path: Path) -> int:
    """The port the bridge bound, once it has written it; RunError if it dies or takes too long."""
    deadline = time.monotonic() + _PORT_WAIT_S
    while not (text := port_file.read_text() if port_file.exists() else "").endswith("\n"):
        # not there yet, or caught between its creation and its write (the line ends in a newline)
        if bridge.poll() is not None:
            raise RunError(f"the bridge exited with code {bridge.returncode} before binding; see {log_path}")
        if time.monotonic() > deadline:
            raise RunError(f"the bridge did not bind within {_PORT_WAIT_S:.0f} s")
        time.sleep(0.02)
    return int(text)


def _wait_for_both(
    bridge: subprocess.Popen[bytes],
    guide: subprocess.Popen[bytes],
    progress: Callable[[float, float], None] | None,
    progress_file: Path,
) -> tuple[int, int]:
    """Exit codes of the bridge and the guidance, showing progress meanwhile."""
    while (guide_rc := guide.poll()) is None and bridge.poll() is None:
        if progress is not None and (shown := read_progress(progress_file)) is not None:
            progress(*shown)
        time.sleep(0.05)
    if guide_rc is not None and guide_rc != 0:
        # the guidance failed: stop the bridge rather than let it time out tick by tick
        try:
            bridge.wait(timeout=5)
        except subprocess.TimeoutExpired:
            bridge.terminate()
    return bridge.wait(), guide.wait(timeout=60)


def check_exits(bridge_rc: int, guide_rc: int, out_dir: Path) -> None:
    """Raise RunError for a run that did not fly: the guidance could not, or the bridge failed."""
    if guide_rc == COULD_NOT_FLY_EXIT_CODE:
        raise RunError(f"the guidance could not fly the mission: {_last_line(out_dir / 'guidance.log')}")
    if bridge_rc != 0:
        raise RunError(f"the bridge exited with code {bridge_rc}; see {out_dir / 'bridge.log'}")


def _bridge_flags(
    out_dir: Path, rerun: RerunOutput | bool | None, progress_file: Path | None, mutes: tuple[str, ...],
    link: str | None, faults: tuple[str, ...],
) -> list[str]:
    """The bridge's options for the run's recording, progress, link and faults."""
    output = rerun_output(out_dir, rerun)
    flags = list(output.sitl_args()) if output is not None else []
    flags += ["--progress-file", str(progress_file)] if progress_file is not None else []
    flags += [a for m in mutes for a in ("--mute", m)] + [a for f in faults for a in ("--fault", f)]
    return flags + (["--link", link] if link is not None else [])


def _fly_processes(mission: Mission, out_dir: Path, port: int, bridge_args: list[str], guide_args: list[str],
                   progress: Callable[[float, float], None] | None) -> tuple[int, int]:
    """Start the bridge, then the guidance on the port it bound, and wait for both: their
    exit codes. Each writes its stderr into the run folder; both are killed if this fails."""
    env = {**os.environ, "PYTHONUNBUFFERED": os.environ.get("PYTHONUNBUFFERED", "1")}
    port_file, progress_file = out_dir / "bridge.port", out_dir / PROGRESS_NAME
    processes: list[subprocess.Popen[bytes]] = []
    with contextlib.ExitStack() as logs:  # the processes' stderr files, closed however the run ends
        bridge_log = logs.enter_context((out_dir / "bridge.log").open("w"))
        guide_log = logs.enter_context((out_dir / "guidance.log").open("w"))
        try:
            bridge = subprocess.Popen(
                _command("sitl", mission.path, "--out", str(out_dir), "--bind", f"127.0.0.1:{port}",
                         "--port-file", str(port_file), *bridge_args),
                stdout=subprocess.DEVNULL, stderr=bridge_log, env=env,
            )
            processes.append(bridge)
            bound = _bound_port(bridge, port_file, out_dir / "bridge.log")
            guide = subprocess.Popen(
                _command("guide", mission.path, "--connect", f"udpout:127.0.0.1:{bound}", "--out", str(out_dir),
                         "--port-file", str(out_dir / GUIDANCE_PORT_NAME), *guide_args),
                stdout=subprocess.DEVNULL, stderr=guide_log, env=env,
            )
            processes.append(guide)
            return _wait_for_both(bridge, guide, progress, progress_file)
        except BaseException:
            for process in processes:
                if process.poll() is None:
                    process.kill()
                    process.wait()
            raise


def run_mission(
    mission: Mission,
    out_dir: Path,
    port: int = 0,
    mutes: tuple[str, ...] = (),
    link: str | None = None,
    faults: tuple[str, ...] = (),
    extra_bridge_args: tuple[str, ...] = (),
    rerun: RerunOutput | bool | None = True,
    progress: Callable[[float, float], None] | None = None,
    wind_source: str | None = None,
    signing_key_file: Path | None = None,
) -> RunResult:
    """Fly ``mission`` with a bridge and a guidance process; write summary.json into ``out_dir``.

    mutes, link, faults: ``--mute``, ``--link`` and ``--fault`` values for the bridge
    (docs/links-and-faults.md); a mute is a ``commands_lost`` fault there.
    wind_source: where the guidance takes each aircraft's wind from (``formation guide
    --wind-source``: auto, message, estimate, none or gusts; None: the mission's [guidance]
    wind_source); signing_key_file: the key both use.
    rerun: True (the default) records ``out_dir/run.rrd``; a :class:`RerunOutput` says
    where else to send the recording; False or None records nothing. progress: called
    with (sim_time_s, bridge_wall_s) while the run goes on (see :class:`ProgressBar`).
    """
    prepare_folder(mission, out_dir)
    progress_file = out_dir / PROGRESS_NAME
    signing_args = _key_args(mission, out_dir, signing_key_file)
    bridge_args = [*_bridge_flags(out_dir, rerun, progress_file if progress is not None else None, mutes, link,
                                  faults), *signing_args, *extra_bridge_args]
    guide_args = [*(() if wind_source is None else ("--wind-source", wind_source)), *signing_args]
    wall_start = time.perf_counter()
    bridge_rc, guide_rc = _fly_processes(mission, out_dir, port, bridge_args, guide_args, progress)
    wall_time_s = time.perf_counter() - wall_start
    check_exits(bridge_rc, guide_rc, out_dir)
    report = summarize(mission, out_dir, wall_time_s=wall_time_s, processes=Processes(bridge_rc, guide_rc))
    return RunResult(report.write(out_dir / "summary.json"), bridge_rc, guide_rc, report)


def logging_overhead(mission: Mission, out_dir: Path, repeats: int = 3) -> dict:
    """Wall time of ``mission`` with Rerun logging over without, same mission, same process.

    Runs alternate (with, without) ``repeats`` times into ``out_dir/with_rerun`` and
    ``out_dir/without_rerun``, so machine noise hits both alike; the ratio is of the medians.
    """
    walls: dict[str, list[float]] = {"with_rerun": [], "without_rerun": []}
    for _ in range(repeats):
        for key, rerun in (("with_rerun", True), ("without_rerun", False)):
            summary = run_mission(mission, out_dir / key, rerun=rerun).summary
            walls[key].append(summary["wall_time_s"])
    with_s, without_s = statistics.median(walls["with_rerun"]), statistics.median(walls["without_rerun"])
    return {
        "mission": mission.name,
        "repeats": repeats,
        "wall_with_rerun_s": walls["with_rerun"],
        "wall_without_rerun_s": walls["without_rerun"],
        "logging_overhead": with_s / without_s,
    }
