"""The parts of a run, built one way for every transport: ``formation sitl`` and ``formation
guide`` (two processes over MAVLink on UDP) and the in-process run
(:mod:`sitl.runs.in_process`) call these, so both fly the same bridge and the same client.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from contract.clock import Clock
from sitl.bridge.config import BridgeConfig
from contract.faults import Fault
from sitl.bridge.observers import TickObserver
from contract.links import LinkModel
from guidance.guide.client import GuidanceClient
from guidance.guide.links import ConnectPlan
from guidance.guide.telemetry import WindSource
from guidance.mission.load import Mission
from sitl.viewer.output import RerunOutput
from contract.wire.memory import GuidanceEnd


def link_and_faults(
    mission: Mission, link: str | None = None, faults: Sequence[str] = (), mutes: Sequence[str] = ()
) -> tuple[LinkModel, tuple[Fault, ...]]:
    """The mission's link and faults with ``--link``, ``--fault`` and ``--mute`` values
    (docs/links-and-faults.md); ValueError with a one-line message naming the option."""
    from guidance.mission.links import with_command_line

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
        link=link,
        faults=faults,
    )


def bridge_observers(
    mission: Mission, rerun: RerunOutput | None, progress_file: Path | None = None
) -> list[TickObserver]:
    """The bridge's observers: a Rerun logger when ``rerun`` is given, a progress file
    (:class:`~sitl.runs.progress.ProgressFile`) when ``progress_file`` is."""
    observers: list[TickObserver] = []
    if rerun is not None:
        from sitl.viewer.logger import RerunLogger

        observers.append(RerunLogger(mission, rerun))
    if progress_file is not None:
        from sitl.runs.progress import ProgressFile

        observers.append(ProgressFile(progress_file))
    return observers


def guidance_client(
    mission: Mission, plan: ConnectPlan, out_dir: Path | None, wind_source: str | None = None,
    links: Sequence[GuidanceEnd] | None = None,
) -> GuidanceClient:
    """The guidance client of ``mission`` over ``plan``'s links (or ``links``, already open),
    writing guidance.npz and guidance.json into ``out_dir``; wind_source: a
    :class:`WindSource` value (auto, message, estimate, none or gusts; None: the mission's)."""
    source = mission.wind_source if wind_source is None else WindSource(wind_source)
    return GuidanceClient(mission, plan, out_dir, wind_source=source, links=links)
