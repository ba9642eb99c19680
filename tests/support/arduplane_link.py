"""A ground station / companion computer for the ArduPlane contract tests.

It speaks to a :class:`sitl.bridge.loop.Bridge` through pymavlink alone
(``mavutil.mavlink_connection("udpout:...")``, the ardupilotmega dialect), never through
the project's encoder, so the bridge is checked against what any MAVLink tool sends.
The only thing it adds to what a companion computer does is the bridge's lockstep
answer (docs/mavlink.md, "Lockstep"): after its commands of a tick it answers the tick's
``TIMESYNC(tc1=0, ts1=t)`` from the lockstep clock with ``TIMESYNC(tc1=ts1=t)``.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as apm

from aircraft import Unicycle
from contract import envelope_for
from sitl.bridge import Bridge, BridgeConfig
from sitl.records import Truth, load_truth

GCS_SYSTEM = 255
GCS_COMPONENT = apm.MAV_COMP_ID_MISSIONPLANNER
#: docs/mavlink.md: the lockstep clock speaks as system 1, component MAV_COMP_ID_USER1.
LOCKSTEP_SOURCE = (1, apm.MAV_COMP_ID_USER1)
GRAVITY_MPS2 = 9.80665

#: ArduPlane's custom modes (ArduPlane/mode.h, Mode::Number).
MANUAL, CIRCLE, FBWA, AUTO, RTL, LOITER, GUIDED = 0, 1, 5, 10, 11, 12, 15

#: ArduPlane keeps a forced roll in centidegrees (GCS_MAVLink_Plane.cpp,
#: handle_set_attitude_target: forced_rpy_cd), so a flown roll may differ from the one
#: sent by up to 0.01 deg; float32 quaternions add ~1e-7 rad.
ROLL_TOLERANCE_RAD = math.radians(0.01)
C172P = envelope_for("c172p")
#: A loiter's fitted centre may sit this fraction of its radius from the point it circles:
#: measured 0.3 % (LOITER, 40 s after entry) and below 0.01 % (RTL, DO_REPOSITION) with
#: the bridge's loiter on the c172p-envelope unicycle; ArduPlane's L1 loiter converges too.
ORBIT_CENTRE_TOLERANCE = 0.02

#: One thing to send: called with the connection's MAVLink object (``conn.mav``).
Action = Callable[[apm.MAVLink], None]


@dataclass(frozen=True)
class Heard:
    """A message received, with the time of the last tick answered before it arrived (s):
    the telemetry of the burst at t_k carries t_(k-1), a reply to what was sent at t_k
    carries t_k."""

    time_s: float
    message: apm.MAVLink_message


@dataclass
class Flight:
    """What one flight left: the truth record, every message heard, the bridge's result."""

    truth: Truth
    heard: list[Heard] = field(default_factory=list)
    result: object = None
    ticks_s: list[float] = field(default_factory=list)

    def of(self, kind: str, system: int | None = None) -> list[Heard]:
        """Messages of one type (from one system), in arrival order."""
        return [h for h in self.heard if h.message.get_type() == kind
                and (system is None or h.message.get_srcSystem() == system)]

    def acks(self, command: int, system: int | None = None) -> list[int]:
        """COMMAND_ACK results for ``command`` (from ``system``), in arrival order."""
        return [h.message.result for h in self.of("COMMAND_ACK", system) if h.message.command == command]

    def mode_at(self, time_s: float, system: int = 1) -> int:
        """custom_mode of ``system``'s last HEARTBEAT heard before the answer to the tick at
        ``time_s``: it shows every command sent before that tick (whether the burst's
        HEARTBEAT or one sent at once on a mode change), none sent at it."""
        modes = [h.message.custom_mode for h in self.of("HEARTBEAT", system) if h.time_s < time_s - 1e-9]
        assert modes, f"no HEARTBEAT from system {system} by t = {time_s}"
        return modes[-1]

    def ignored(self, reason: str) -> int:
        """How many incoming things the bridge counted as ignored for ``reason``
        (``bridge.json``'s ``ignored``, keys of sitl.records.outcome.Ignored)."""
        return self.result.counters.ignored[reason]  # type: ignore[attr-defined]

    def rows(self, start_s: float, end_s: float = math.inf):
        """Truth rows with start_s <= time < end_s (a boolean mask)."""
        time_s = self.truth.time_s
        return (time_s >= start_s - 1e-9) & (time_s < end_s - 1e-9)

    def series(self, field_name: str, vehicle: int = 0):
        """One truth column, (n_ticks + 1,), of vehicle index ``vehicle``."""
        return getattr(self.truth, field_name)[:, vehicle]


def unicycle(name: str = "one", north_m: float = 0.0, east_m: float = 0.0, heading_rad: float = 0.0,
             airspeed_mps: float = 40.0, altitude_m: float = 300.0) -> Unicycle:
    """An ideal aircraft inside the c172p's envelope (bank limit 45 deg, 30..65 m/s)."""
    return Unicycle(name, north_m, east_m, heading_rad, airspeed_mps, altitude_m, envelope=C172P, physics_dt_s=0.01)


def orbit_centre(north_m: np.ndarray, east_m: np.ndarray) -> tuple[float, float, float]:
    """(north, east, radius) of the circle that fits a track best (an algebraic least-squares
    fit, exact for points on a circle, whatever arc of it they cover)."""
    a = np.column_stack([2 * north_m, 2 * east_m, np.ones_like(north_m)])
    (n, e, c), *_ = np.linalg.lstsq(a, north_m**2 + east_m**2, rcond=None)
    return float(n), float(e), float(math.sqrt(c + n * n + e * e))


def at(schedule: Mapping[float, Sequence[Action]]) -> Callable[[float], Sequence[Action]]:
    """A script sending ``schedule[t]`` at the tick whose time is t (to 1 ms)."""
    by_ms = {int(round(t * 1000)): list(actions) for t, actions in schedule.items()}
    return lambda time_s: by_ms.get(int(round(time_s * 1000)), [])


def fly(
    vehicles: Sequence,
    tmp_path: Path,
    duration_s: float,
    script: Callable[[float], Sequence[Action]] = lambda time_s: [],
    **config: object,
) -> Flight:
    """Fly ``vehicles`` on a lockstep bridge in a thread while this ground station runs
    ``script`` (tick time in s -> actions); returns the flight once the bridge is done."""
    settings = {"guidance_hz": 20.0, "telemetry_hz": 20.0, "startup_timeout_s": 20.0,
                "lockstep_timeout_s": 20.0, **config}
    bridge = Bridge(vehicles, BridgeConfig(duration_s=duration_s, bind_port=0, out_dir=tmp_path, **settings))
    outcome: dict[str, object] = {}

    def run() -> None:
        try:
            outcome["result"] = bridge.run()
        except BaseException as error:  # surfaced below
            outcome["error"] = error

    thread = threading.Thread(target=run, name="bridge", daemon=True)
    thread.start()
    flight = Flight(truth=None)  # type: ignore[arg-type]  # filled once the bridge is done
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{bridge.port}", source_system=GCS_SYSTEM,
                                      source_component=GCS_COMPONENT, dialect="ardupilotmega")
    try:
        _serve(conn, script, flight, thread)
    finally:
        conn.close()
        thread.join(30.0)
    if "error" in outcome:
        raise outcome["error"]  # type: ignore[misc]
    flight.result = outcome["result"]
    flight.truth = load_truth(tmp_path / "truth.npz")
    return flight


def _serve(conn, script: Callable[[float], Sequence[Action]], flight: Flight, bridge: threading.Thread) -> None:
    conn.mav.heartbeat_send(apm.MAV_TYPE_GCS, apm.MAV_AUTOPILOT_INVALID, 0, 0, apm.MAV_STATE_ACTIVE)
    tick_s = 0.0
    while True:
        message = conn.recv_match(blocking=True, timeout=0.2)
        if message is None:
            if not bridge.is_alive():
                return
            continue
        kind = message.get_type()
        if kind == "BAD_DATA":
            continue
        source = (message.get_srcSystem(), message.get_srcComponent())
        if kind == "TIMESYNC" and message.tc1 == 0 and source == LOCKSTEP_SOURCE:
            tick_s = message.ts1 * 1e-9
            flight.ticks_s.append(tick_s)
            for action in script(tick_s):
                action(conn.mav)
            conn.mav.timesync_send(message.ts1, message.ts1)
        flight.heard.append(Heard(tick_s, message))


# ---- what a ground station sends ---------------------------------------------------


def long(command: int, *params: float, system: int = 1, component: int = 1) -> Action:
    """COMMAND_LONG with params 1..7 (missing ones 0)."""
    p = [*params, *([0.0] * (7 - len(params)))]
    return lambda mav: mav.command_long_send(system, component, command, 0, *p)


def command_int(command: int, frame: int, *params: float, x: int = 0, y: int = 0, z: float = 0.0,
                system: int = 1, component: int = 1) -> Action:
    """COMMAND_INT with params 1..4 (missing ones 0) and x, y (1e7 deg), z."""
    p = [*params, *([0.0] * (4 - len(params)))]
    return lambda mav: mav.command_int_send(system, component, frame, command, 0, 0, *p, x, y, z)


def set_mode(custom_mode: int, base_mode: int = apm.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, system: int = 1) -> Action:
    """The SET_MODE message (not the command)."""
    return lambda mav: mav.set_mode_send(system, base_mode, custom_mode)


def do_set_mode(custom_mode: int, system: int = 1) -> Action:
    return long(apm.MAV_CMD_DO_SET_MODE, apm.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode, system=system)


def roll_quaternion(roll_rad: float, pitch_rad: float = 0.0) -> list[float]:
    """[w, x, y, z] of a roll then pitch (yaw 0), as SET_ATTITUDE_TARGET carries it."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    return [cr * cp, sr * cp, cr * sp, -sr * sp]


#: Roll only (ArduPlane reads the rate-ignore bits as "which Euler angle of q" once
#: ATTITUDE_IGNORE is set): attitude ignored, pitch and yaw rates ignored, roll rate
#: not, throttle ignored.
ROLL_ONLY_MASK = (apm.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE | apm.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
                  | apm.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                  | apm.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)


def attitude(roll_rad: float, type_mask: int = ROLL_ONLY_MASK, pitch_rad: float = 0.0,
             body_rates_rps: tuple[float, float, float] = (0.0, 0.0, 0.0), thrust: float = 0.0,
             system: int = 1, component: int = 1) -> Action:
    q = roll_quaternion(roll_rad, pitch_rad)
    return lambda mav: mav.set_attitude_target_send(0, system, component, type_mask, q, *body_rates_rps, thrust)


def param_read(name: str, system: int = 1) -> Action:
    return lambda mav: mav.param_request_read_send(system, 1, name.encode("ascii"), -1)


def param_set(name: str, value: float, system: int = 1) -> Action:
    return lambda mav: mav.param_set_send(system, 1, name.encode("ascii"), value, apm.MAV_PARAM_TYPE_REAL32)


def params_heard(flight: Flight, system: int = 1) -> dict[str, list[float]]:
    """PARAM_VALUEs from ``system``: name -> values in arrival order."""
    values: dict[str, list[float]] = {}
    for heard in flight.of("PARAM_VALUE", system):
        name = heard.message.param_id
        name = name.decode("ascii") if isinstance(name, bytes) else name
        values.setdefault(name, []).append(heard.message.param_value)
    return values
