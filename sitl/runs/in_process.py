"""A run in one process: the bridge and the guidance client of ``formation run``, the same
MAVLink bytes in lockstep, passed through memory (:mod:`contract.wire.memory`) instead of
loopback UDP. The run folder gets the same files as :func:`~sitl.runs.orchestrate.run_mission`
writes (truth.npz, bridge.json, the tlogs, guidance.npz, guidance.json, summary.json,
bridge.log, guidance.log), and the summary's figures of flight are those of the UDP run
(tests/system/test_in_process_transport.py shows it; docs/performance.md says what it saves).

The bridge runs in a thread of its own, the guidance in the caller's; whichever ends
first in failure stops the other: a bridge that raises breaks the pipe (the guidance
wakes and stops at once), a guidance that stops early stops the bridge after its tick.

Signing. Nothing of an in-process run leaves the process, so nobody can forge or watch its
packets, and signing costs CPU on both ends: the run signs only when ``signing_key_file``
is given (the mission's ``[sitl] signing_key_file`` is for links that leave the process,
and is not used here). Signing changes the packets' bytes and how they are batched, not
what is flown: the summary's figures of flight are the same signed or not.
"""

from __future__ import annotations

import contextlib
import threading
import time
import traceback
from pathlib import Path
from typing import TextIO

from contract.wire import KeyFileError, MemoryPipe, PipeClosedError, read_key_file
from guidance.command import guidance_client
from guidance.guide import (
    COULD_NOT_FLY_EXIT_CODE,
    ConnectPlan,
    GuidanceClient,
    HandshakeError,
    LinkError,
    LinkSigning,
    LinkSpec,
)
from guidance.mission import Mission
from sitl.bridge import Bridge, TickObserver, new_parser
from sitl.records import BridgeResult
from sitl.runs.assembly import bridge_config, bridge_observers, link_and_faults
from sitl.runs.fleet import build_vehicles
from sitl.runs.orchestrate import RunError, RunResult, check_exits, prepare_folder, rerun_output
from sitl.runs.summary import Processes, summarize
from sitl.viewer import RerunOutput

#: What the guidance's exit code would be when it lost contact (``formation guide``).
LOST_CONTACT_EXIT_CODE = 3
#: Wall seconds to wait for the bridge to end once it has been told to stop (it stops
#: after the tick it is in, well under a second).
_STOP_WAIT_S = 60.0


class _BridgeThread(threading.Thread):
    """Runs the bridge; keeps its result or the exception it raised (and then breaks the pipe)."""

    def __init__(self, bridge: Bridge, pipe: MemoryPipe, log: TextIO) -> None:
        super().__init__(name="bridge", daemon=True)  # daemon: never keeps a process alive
        self.bridge = bridge
        self._pipe = pipe
        self._log = log
        self.result: BridgeResult | None = None
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            self.result = self.bridge.run()
        except BaseException as err:  # reported by the caller's thread, which raises
            self.error = err
            self._log.write("".join(traceback.format_exception(err)))
            self._pipe.break_(f"{type(err).__name__}: {err}")


def _key(signing_key_file: Path | None) -> bytes | None:
    if signing_key_file is None:
        return None
    try:
        return read_key_file(signing_key_file)
    except KeyFileError as err:
        raise RunError(f"signing key: {err}") from None


def _client(mission: Mission, pipe: MemoryPipe, out_dir: Path, wind_source: str | None,
            key: bytes | None) -> GuidanceClient:
    """The guidance client of ``formation guide``, every aircraft on the pipe's guidance end."""
    spec = LinkSpec("memory", signing_key=key)
    plan = ConnectPlan((spec,), {v.name: 0 for v in mission.vehicles})
    end = pipe.guidance(spec, None if key is None else LinkSigning(key))
    return guidance_client(mission, plan, out_dir, wind_source, links=[end])


def _guide(client: GuidanceClient, log: TextIO) -> int:
    """Fly the client in this thread; its exit code as ``formation guide`` gives it."""
    try:
        result = client.run()
    except (HandshakeError, LinkError) as err:
        log.write(f"formation guide: {err}\n")
        return COULD_NOT_FLY_EXIT_CODE
    if result.lost_contact:
        heard = f"at {result.sim_time_s:.1f} s" if result.ticks else "before the first tick"
        log.write(f"formation guide: lost contact with the in-process bridge {heard}\n")
        return LOST_CONTACT_EXIT_CODE
    return 0


def _fly(bridge: Bridge, client: GuidanceClient, pipe: MemoryPipe, bridge_log: TextIO, guide_log: TextIO) -> int:
    """Both ends to their end; the guidance's exit code. RunError when the bridge failed."""
    thread = _BridgeThread(bridge, pipe, bridge_log)
    thread.start()
    guide_rc: int | None = None
    try:
        guide_rc = _guide(client, guide_log)
    except PipeClosedError:
        pass  # the bridge failed: said below
    finally:
        if guide_rc != 0:
            bridge.stop()  # rather than let it time out tick by tick without an answer
        thread.join(_STOP_WAIT_S)
    if thread.is_alive():
        raise RunError(f"the in-process bridge did not stop within {_STOP_WAIT_S:.0f} s of the guidance's end")
    if thread.error is not None:
        raise RunError(f"the bridge failed: {type(thread.error).__name__}: {thread.error}; "
                       f"see {getattr(bridge_log, 'name', 'bridge.log')}") from thread.error
    assert guide_rc is not None  # the guidance ends by the pipe only when the bridge failed
    if thread.result is not None:
        bridge_log.write(f"bridge: {thread.result.sim_time_s:.1f} s simulated in {thread.result.wall_time_s:.1f} s\n")
    return guide_rc


def run_mission_in_process(
    mission: Mission,
    out_dir: Path,
    rerun: RerunOutput | bool | None = False,
    mutes: tuple[str, ...] = (),
    link: str | None = None,
    faults: tuple[str, ...] = (),
    wind_source: str | None = None,
    signing_key_file: Path | None = None,
    observers: tuple[TickObserver, ...] = (),
) -> RunResult:
    """Fly ``mission`` with the bridge and the guidance in this process; write the run folder
    ``out_dir`` as :func:`~sitl.runs.orchestrate.run_mission` does, summary.json included.

    rerun, mutes, link, faults, wind_source: as for ``run_mission`` (rerun False: no
    recording, the default here). signing_key_file: sign with this key (default: unsigned;
    the module docstring says why). observers: more tick observers for the bridge (they are
    closed at the end). RunError when the guidance could not fly the mission (with its
    reason, as ``run_mission`` words it), when the bridge failed, or for a bad option.
    The summary's ``processes`` are the exit codes the two commands would have given.
    """
    prepare_folder(mission, out_dir)
    try:
        link_model, fault_list = link_and_faults(mission, link, faults, mutes)
    except ValueError as err:
        raise RunError(str(err)) from None
    key = _key(signing_key_file)
    wall_start = time.perf_counter()
    with contextlib.ExitStack() as stack:
        bridge_log = stack.enter_context((out_dir / "bridge.log").open("w"))
        guide_log = stack.enter_context((out_dir / "guidance.log").open("w"))
        vehicles = build_vehicles(mission)
        for vehicle in vehicles:
            stack.callback(vehicle.close)
        config = bridge_config(mission, link_model, fault_list, out_dir=out_dir)
        watching = [*bridge_observers(mission, rerun_output(out_dir, rerun)), *observers]
        pipe = MemoryPipe()
        bridge = Bridge(vehicles, config, watching, signing_key=key, link=pipe.bridge(new_parser))
        try:
            client = _client(mission, pipe, out_dir, wind_source, key)
        except BaseException:
            bridge.close()
            raise
        signed = ", signed" if key is not None else ""
        bridge_log.write(f"bridge: {len(vehicles)} vehicles in process ({config.clock}{signed})\n")
        guide_rc = _fly(bridge, client, pipe, bridge_log, guide_log)
    wall_time_s = time.perf_counter() - wall_start
    check_exits(0, guide_rc, out_dir)  # the bridge's failures were raised above
    report = summarize(mission, out_dir, wall_time_s=wall_time_s, processes=Processes(0, guide_rc))
    return RunResult(report.write(out_dir / "summary.json"), 0, guide_rc, report)
