"""The simulator's parts of a run, built one way for every transport: ``formation sitl``
(a process of its own, over MAVLink on UDP) and the in-process run
(:mod:`sitl.runs.in_process`) call these, so both fly the same bridge; the guidance client
of both is :func:`guidance.command.guidance_client`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from contract import Clock, Fault, LinkModel
from guidance.mission import Mission, with_command_line
from sitl.bridge import BridgeConfig, TickObserver
from sitl.runs.progress import ProgressFile
from sitl.viewer import RerunLogger, RerunOutput


def link_and_faults(
    mission: Mission, link: str | None = None, faults: Sequence[str] = (), mutes: Sequence[str] = ()
) -> tuple[LinkModel, tuple[Fault, ...]]:
    """The mission's link and faults with ``--link``, ``--fault`` and ``--mute`` values
    (docs/links-and-faults.md); ValueError with a one-line message naming the option."""
    return with_command_line(mission.link, mission.faults, [v.name for v in mission.vehicles], mission.duration_s,
                             link, faults, mutes)


def bridge_config(
    mission: Mission,
    link: LinkModel,
    faults: tuple[Fault, ...],
    bind: tuple[str, int] | None = None,
    outputs: Sequence[tuple[str, int]] = (),
    clock: Clock | None = None,
    speedup: float | None = None,
    out_dir: Path | None = None,
) -> BridgeConfig:
    """The bridge's configuration for ``mission``: its rates, clock, speed-up, failsafe
    timeout, home and start modes, with the given link and faults. bind: the UDP (host,
    port) (default the mission's ``[sitl]``); outputs: extra destinations (default the
    mission's); clock, speedup: overrides; out_dir: where the records go (None: nowhere)."""
    host, port = bind or (mission.sitl.bind_host, mission.sitl.bind_port)
    return BridgeConfig(
        duration_s=mission.duration_s,
        guidance_hz=mission.rates.guidance_hz,
        telemetry_hz=mission.rates.telemetry_hz,
        clock=clock or mission.clock,
        speedup=speedup or mission.speedup,
        bind_host=host,
        bind_port=port,
        outputs=tuple(outputs or mission.sitl.outputs),
        failsafe_timeout_s=mission.sitl.failsafe_timeout_s,
        home_lat_deg=mission.home_point.lat_deg,
        home_lon_deg=mission.home_point.lon_deg,
        home_alt_m=mission.home_point.alt_m,
        out_dir=out_dir,
        start_modes=tuple(v.mode for v in mission.vehicles),
        origins=tuple(mission.ekf_origin(v.name) for v in mission.vehicles),
        link=link,
        faults=faults,
        end_mode=mission.end_mode,
    )


def bridge_observers(
    mission: Mission, rerun: RerunOutput | None, progress_file: Path | None = None
) -> list[TickObserver]:
    """The bridge's observers: a Rerun logger when ``rerun`` is given, a progress file
    (:class:`~sitl.runs.progress.ProgressFile`) when ``progress_file`` is."""
    observers: list[TickObserver] = []
    if rerun is not None:
        observers.append(RerunLogger(mission, rerun))
    if progress_file is not None:
        observers.append(ProgressFile(progress_file))
    return observers
