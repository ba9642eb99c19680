"""The truth record: every vehicle's state at every tick, straight from the simulation.

:class:`TruthRecorder` is a tick observer that fills preallocated arrays and writes
``truth.npz`` on close; :func:`load_truth` reads it back. Row k holds the state at tick
time t_k and the command being flown then. The wind columns are the wind at the
aircraft without its turbulence (steady plus gust) and the turbulence apart, m/s;
``throttle_norm`` is the inner loop's throttle demand (0..1) and ``engine_failed`` whether
the engine is out. A file written before a column existed does not load.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aircraft import VehicleState

#: Float columns taken from VehicleState, one (n_ticks, n_vehicles) array each.
STATE_FIELDS = (
    "north_m",
    "east_m",
    "altitude_m",
    "heading_rad",
    "airspeed_mps",
    "ground_speed_mps",
    "course_rad",
    "turn_rate_rps",
    "velocity_north_mps",
    "velocity_east_mps",
    "climb_rate_mps",
    "bank_rad",
    "angle_of_attack_rad",
    "track_rad",
    "wind_north_mps",
    "wind_east_mps",
    "turbulence_north_mps",
    "turbulence_east_mps",
    "throttle_norm",
)
#: Float columns taken from the flown command.
#: flown_bank_rad is NaN while a track-rate command is flown.
FLOWN_FIELDS = ("flown_airspeed_mps", "flown_turn_rate_rps", "flown_altitude_m", "flown_bank_rad")
FLAG_FIELDS = ("clamped", "failsafe", "engine_failed")
#: Integer columns: ``mode``, the ArduPlane mode number flown (-1 when not told).
INTEGER_FIELDS = ("mode",)
ARRAY_FIELDS = STATE_FIELDS + FLOWN_FIELDS + FLAG_FIELDS + INTEGER_FIELDS


@dataclass(frozen=True)
class Truth:
    """A loaded truth record: ``time_s`` (n_ticks,), ``names`` (n_vehicles,), and one
    (n_ticks, n_vehicles) array per field of :data:`ARRAY_FIELDS`."""

    time_s: np.ndarray
    names: tuple[str, ...]
    north_m: np.ndarray
    east_m: np.ndarray
    altitude_m: np.ndarray
    heading_rad: np.ndarray
    airspeed_mps: np.ndarray
    ground_speed_mps: np.ndarray
    course_rad: np.ndarray
    turn_rate_rps: np.ndarray
    velocity_north_mps: np.ndarray
    velocity_east_mps: np.ndarray
    climb_rate_mps: np.ndarray
    bank_rad: np.ndarray
    angle_of_attack_rad: np.ndarray
    track_rad: np.ndarray
    wind_north_mps: np.ndarray
    wind_east_mps: np.ndarray
    turbulence_north_mps: np.ndarray
    turbulence_east_mps: np.ndarray
    throttle_norm: np.ndarray
    flown_airspeed_mps: np.ndarray
    flown_turn_rate_rps: np.ndarray
    flown_altitude_m: np.ndarray
    flown_bank_rad: np.ndarray
    clamped: np.ndarray
    failsafe: np.ndarray
    engine_failed: np.ndarray
    mode: np.ndarray

    def vehicle(self, name: str) -> int:
        """Column index of the vehicle called ``name``."""
        return self.names.index(name)


class TruthRecorder:
    """Tick observer writing ``path`` (an .npz) when closed."""

    def __init__(self, path: Path, names: Sequence[str], expected_ticks: int) -> None:
        self.path = Path(path)
        self.names = tuple(names)
        self._rows = 0
        n = len(self.names)
        capacity = max(1, expected_ticks)
        self._time_s = np.zeros(capacity)
        # Rows of (field, vehicle): one tick is a single numpy assignment from nested lists.
        self._floats = np.zeros((capacity, len(STATE_FIELDS) + len(FLOWN_FIELDS), n))
        self._flags = np.zeros((capacity, len(FLAG_FIELDS), n), dtype=bool)
        self._modes = np.full((capacity, n), -1, dtype=np.int16)
        self._next_modes: Sequence[int] | None = None
        self._closed = False

    @property
    def rows(self) -> int:
        return self._rows

    def on_tick(self, time_s: float, states: Sequence[VehicleState], failsafe: Sequence[bool]) -> None:
        row = self._rows
        if row == len(self._time_s):
            self._grow()
        self._time_s[row] = time_s
        self._floats[row] = [
            [s.north_m for s in states],
            [s.east_m for s in states],
            [s.altitude_m for s in states],
            [s.heading_rad for s in states],
            [s.airspeed_mps for s in states],
            [s.ground_speed_mps for s in states],
            [s.course_rad for s in states],
            [s.turn_rate_rps for s in states],
            [s.velocity_north_mps for s in states],
            [s.velocity_east_mps for s in states],
            [s.climb_rate_mps for s in states],
            [s.bank_rad for s in states],
            [s.angle_of_attack_rad for s in states],
            [s.track_rad for s in states],
            [s.wind_north_mps for s in states],
            [s.wind_east_mps for s in states],
            [s.turbulence_north_mps for s in states],
            [s.turbulence_east_mps for s in states],
            [s.throttle_norm for s in states],
            [s.flown.airspeed_mps for s in states],
            [s.flown.turn_rate_rps for s in states],
            [s.flown.altitude_m for s in states],
            [math.nan if s.flown.bank_rad is None else s.flown.bank_rad for s in states],
        ]
        self._flags[row] = [[s.flown.clamped for s in states], list(failsafe), [s.engine_failed for s in states]]
        if self._next_modes is not None:
            self._modes[row] = self._next_modes
            self._next_modes = None
        self._rows = row + 1

    def on_modes(self, time_s: float, modes: Sequence[int]) -> None:
        """The modes of the next :meth:`on_tick`'s row."""
        self._next_modes = modes

    def on_event(self, time_s: float, vehicle: str, kind: str, text: str) -> None:
        pass

    def _grow(self) -> None:
        self._time_s = np.concatenate([self._time_s, np.zeros_like(self._time_s)])
        self._floats = np.concatenate([self._floats, np.zeros_like(self._floats)])
        self._flags = np.concatenate([self._flags, np.zeros_like(self._flags)])
        self._modes = np.concatenate([self._modes, np.full_like(self._modes, -1)])

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        n = self._rows
        arrays: dict[str, Any] = {"time_s": self._time_s[:n], "names": np.array(self.names)}
        for k, field in enumerate(STATE_FIELDS + FLOWN_FIELDS):
            arrays[field] = np.ascontiguousarray(self._floats[:n, k, :])
        for k, field in enumerate(FLAG_FIELDS):
            arrays[field] = np.ascontiguousarray(self._flags[:n, k, :])
        arrays["mode"] = np.ascontiguousarray(self._modes[:n])
        np.savez(self.path, **arrays)


def load_truth(path: Path) -> Truth:
    """Read a ``truth.npz`` written by :class:`TruthRecorder`."""
    with np.load(Path(path), allow_pickle=False) as data:
        return Truth(
            time_s=data["time_s"],
            names=tuple(str(name) for name in data["names"]),
            **{field: data[field] for field in ARRAY_FIELDS},
        )
