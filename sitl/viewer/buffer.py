"""The logger's per-tick store: each member's pose and each vehicle's commands, copied
into preallocated arrays every tick (no Rerun call), doubled when full.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from aircraft import VehicleCommand, VehicleState
from guidance.law import VirtualLeader

# Columns of the per-member pose array: north_m, east_m, altitude_m, heading_rad (the
# yaw: where the nose points), airspeed_mps, turn_rate_rps, track_rad (the air-relative
# track angle: the unicycle's heading), wind_north_mps, wind_east_mps (zero for a
# virtual root).
N, E, ALT, HDG, V, W, TRK, WN, WE = range(9)
# Columns of the per-vehicle command array: the flown (clamped) command, then the one
# guidance asked for (NaN until the bridge reports one).
FLOWN_V, FLOWN_W, FLOWN_ALT, CMD_V, CMD_W, CMD_ALT = range(6)


class TickBuffer:
    """Rows of the run so far, one per tick.

    ``members``: the flown vehicles in bridge order, then a virtual root if ``leader``
    is given (integrated here at each tick time, flying at ``root_altitude_m``, advanced
    with ``wind_ne_mps``, m/s, which an air-frame leader drifts with).
    ``capacity``: rows to allocate up front. Arrays: ``time_s`` (rows,), ``pose``
    (rows, 9, members) with columns :data:`N` ... :data:`WE`, ``cmd`` (rows, 6,
    vehicles) with columns :data:`FLOWN_V` ... :data:`CMD_ALT`, and ``distance_m``
    (rows, vehicles), each follower's distance to its target, NaN until filled.
    """

    def __init__(self, members: Sequence[str], n_vehicles: int, capacity: int,
                 leader: VirtualLeader | None = None, root_altitude_m: float = 0.0,
                 wind_ne_mps: tuple[float, float] = (0.0, 0.0)) -> None:
        if len(members) != n_vehicles + (leader is not None):
            raise ValueError(f"{len(members)} members for {n_vehicles} vehicles and "
                             f"{'a' if leader else 'no'} virtual root")
        self.members = tuple(members)
        self._column = {name: k for k, name in enumerate(self.members)}
        self._leader = leader
        self._root_altitude_m = root_altitude_m
        self._wind_ne_mps = wind_ne_mps
        capacity = max(1, capacity)
        self.time_s = np.zeros(capacity)
        self.pose = np.zeros((capacity, 9, len(self.members)))
        self.cmd = np.full((capacity, 6, n_vehicles), np.nan)
        self.distance_m = np.full((capacity, n_vehicles), np.nan)
        self.rows = 0
        self._requests: Sequence[VehicleCommand] | None = None

    def column(self, name: str) -> int:
        """The index of member ``name`` in the last axis of ``pose`` (and of ``cmd``)."""
        return self._column[name]

    def set_requests(self, requests: Sequence[VehicleCommand]) -> None:
        """The commands guidance asked for, one per vehicle, stored with the next :meth:`append`."""
        self._requests = requests

    def append(self, time_s: float, states: Sequence[VehicleState]) -> None:
        """Store one tick at sim time ``time_s`` (s): the vehicles' states and the last requests."""
        row = self.rows
        if row == len(self.time_s):
            self._grow()
        self.time_s[row] = time_s
        pose = [
            [s.north_m for s in states],
            [s.east_m for s in states],
            [s.altitude_m for s in states],
            [s.heading_rad for s in states],
            [s.airspeed_mps for s in states],
            [s.turn_rate_rps for s in states],
            [s.track_rad for s in states],
            [s.wind_north_mps for s in states],
            [s.wind_east_mps for s in states],
        ]
        if self._leader is not None:
            self._leader.advance_to(time_s, self._wind_ne_mps)
            m = self._leader.motion()
            for column, value in zip(pose, (m.north_m, m.east_m, self._root_altitude_m, m.heading_rad,
                                            m.speed_mps, m.turn_rate_rps, m.heading_rad, 0.0, 0.0), strict=True):
                column.append(value)
        self.pose[row] = pose
        requests = self._requests
        nan = [np.nan] * len(states)
        self.cmd[row] = [
            [s.flown.airspeed_mps for s in states],
            [s.flown.turn_rate_rps for s in states],
            [s.flown.altitude_m for s in states],
            [r.airspeed_mps for r in requests] if requests is not None else nan,
            [r.turn_rate_rps for r in requests] if requests is not None else nan,
            [r.altitude_m for r in requests] if requests is not None else nan,
        ]
        self.rows = row + 1

    def _grow(self) -> None:
        self.time_s = np.concatenate([self.time_s, np.zeros_like(self.time_s)])
        self.pose = np.concatenate([self.pose, np.zeros_like(self.pose)])
        self.cmd = np.concatenate([self.cmd, np.full_like(self.cmd, np.nan)])
        self.distance_m = np.concatenate([self.distance_m, np.full_like(self.distance_m, np.nan)])
