"""Shipped missions flown end to end and read back: summary.json, truth.npz, guidance.npz
and the vehicles' tlogs, as one :class:`Flight` per mission."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pymavlink import mavutil

from contract import EkfOrigin, LocalFrame, OriginPlacement
from sitl.mission import load_mission
from sitl.records import Truth, load_truth
from sitl.runs import run_mission

from helpers import REPO_ROOT

MISSIONS = REPO_ROOT / "missions"
#: Every shipped mission, by name.
SHIPPED = tuple(sorted(p.stem for p in MISSIONS.glob("*.toml")))


@dataclass(frozen=True)
class GuidanceRecord:
    """guidance.npz: per tick (row k is tick k) and vehicle (root column first).

    commanded_airspeed_mps: the airspeed each setpoint asked for, m/s. target_speed_mps:
    v_tilde of the follower's adjoint orbit (14), m/s. NaN where nothing was computed;
    seen: the ticks guidance answered.
    """

    time_s: np.ndarray
    names: tuple[str, ...]
    seen: np.ndarray
    commanded_airspeed_mps: np.ndarray
    target_speed_mps: np.ndarray

    def column(self, name: str) -> int:
        """Column index of the vehicle called ``name``."""
        return self.names.index(name)


def load_guidance(path: Path) -> GuidanceRecord:
    """Read a ``guidance.npz`` written by the guidance client."""
    with np.load(path, allow_pickle=False) as data:
        return GuidanceRecord(
            time_s=data["time_s"],
            names=tuple(str(n) for n in data["names"]),
            seen=data["seen"],
            commanded_airspeed_mps=data["commanded_airspeed_mps"],
            target_speed_mps=data["target_speed_mps"],
        )


class Flight:
    """One mission flown through ``formation run`` (or read from a finished run folder)."""

    def __init__(self, name: str, out: Path, fly: bool = True) -> None:
        self.mission = load_mission(MISSIONS / f"{name}.toml")
        if fly:
            self.summary = run_mission(self.mission, out).summary
        else:
            self.summary = json.loads((out / "summary.json").read_text())
        self.out = out
        self.truth: Truth = load_truth(out / "truth.npz")
        self.guidance = load_guidance(out / "guidance.npz")
        frame = LocalFrame(*self.mission.home)
        self.log = {v.name: self._read_tlog(out / f"{v.name}.tlog", frame) for v in self.mission.vehicles}

    @staticmethod
    def _read_tlog(path: Path, frame: LocalFrame) -> dict[str, dict[int, tuple]]:
        """The tlog's series; LOCAL_POSITION_NED placed in the mission's frame about the
        aircraft's GPS_GLOBAL_ORIGIN (which comes first), as the guidance places it."""
        log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
        series: dict[str, dict[int, tuple]] = {"LOCAL_POSITION_NED": {}, "ATTITUDE": {}, "VFR_HUD": {}}
        placement: OriginPlacement | None = None
        while (m := log.recv_match(type=[*series, "GPS_GLOBAL_ORIGIN"])) is not None:
            if m.get_type() == "VFR_HUD":
                series["VFR_HUD"][len(series["VFR_HUD"])] = (m.airspeed,)
            elif m.get_type() == "GPS_GLOBAL_ORIGIN":
                placement = OriginPlacement(EkfOrigin(m.latitude, m.longitude, m.altitude), frame)
            elif m.get_type() == "LOCAL_POSITION_NED":
                assert placement is not None, f"{path}: a LOCAL_POSITION_NED before any GPS_GLOBAL_ORIGIN"
                north_m, east_m, _, vn, ve = placement.place(m.x, m.y, m.z, m.vx, m.vy)
                series["LOCAL_POSITION_NED"][m.time_boot_ms] = (north_m, east_m, vn, ve)
            else:
                series["ATTITUDE"][m.time_boot_ms] = (m.yaw,)
        return series

    def pose(self, name: str, time_s: float) -> tuple[float, float, float]:
        """(north m, east m, heading rad) of ``name`` at ``time_s`` from its tlog; the
        heading is the unicycle's, the air-relative track (docs/paper.md §8): in the calm air
        these missions fly, the direction of LOCAL_POSITION_NED's ground velocity."""
        ms = int(round(time_s * 1000))
        x, y, vx, vy = self.log[name]["LOCAL_POSITION_NED"][ms]
        return x, y, math.atan2(vy, vx)

    def relative(self, a: str, b: str, time_s: float) -> np.ndarray:
        """b in a's frame (its heading the air-relative track), [forward, right] m, from the tlogs."""
        na, ea, ha = self.pose(a, time_s)
        nb, eb, _ = self.pose(b, time_s)
        c, s = math.cos(ha), math.sin(ha)
        return np.array([c * (nb - na) + s * (eb - ea), -s * (nb - na) + c * (eb - ea)])

    def segment_ends(self) -> list[float]:
        """A second before the end of every segment after the first: steady states, s."""
        ends, t = [], 0.0
        for k, seg in enumerate(self.mission.formation.profile.segments):
            t += seg.duration_s
            if k > 0:
                ends.append(t - 1.0)
        return ends

    def vehicle(self, name: str) -> dict:
        """The summary.json entry of vehicle ``name``."""
        return next(v for v in self.summary["vehicles"] if v["name"] == name)

    def pair(self, a: str, b: str) -> dict:
        """The summary.json entry of the pair (a, b), in either order."""
        return next(p for p in self.summary["pairs"] if {p["a"], p["b"]} == {a, b})


def flight_cache(out_dir: Callable[[str], Path]) -> Callable[[str], Flight]:
    """fly(name): the mission ``name`` flown into ``out_dir(name)`` on first call, then reused."""
    cache: dict[str, Flight] = {}

    def fly(name: str) -> Flight:
        if name not in cache:
            cache[name] = Flight(name, out_dir(name))
        return cache[name]

    return fly
