"""A fake ArduPlane for the guidance's tests, written with pymavlink alone (not the
project's encoder): aircraft on one UDP port, ticked in lockstep or on the wall clock.

It answers as ArduPlane's source does (ArduPlane/GCS_MAVLink_Plane.cpp,
ArduPlane/mode_guided.cpp, libraries/GCS_MAVLink/GCS_Common.cpp): PARAM_VALUE for the
names it has and silence for the rest, DO_SET_MODE -> ACCEPTED or FAILED, SET_MODE with no
COMMAND_ACK, GUIDED_CHANGE_SPEED / _ALTITUDE -> FAILED outside GUIDED or outside the
airspeed limits, DENIED for a non-airspeed speed type or an altitude of 0 or -1, and
SET_ATTITUDE_TARGET read through the inverted type_mask, in GUIDED only. Each aircraft has
the mission's EKF origin for it (Mission.ekf_origin): its LOCAL_POSITION_NED is about that
origin (contract.local_about_origin); GPS_GLOBAL_ORIGIN is sent in the first burst, as
ArduPilot sends it when home is set, and on REQUEST_MESSAGE(49) (``origin=False``: never
sent, the request acknowledged, as ArduPilot does with no origin yet).
"""

from __future__ import annotations

import dataclasses
import math
import socket
import threading
import time
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as apm

from aircraft import VehicleCommand
from contract import EkfOrigin, LocalFrame, local_about_origin
from guidance.guide import GuidanceClient
from sitl.mission import load_mission
from sitl.runs import build_vehicles

from helpers import REPO_ROOT

ROOT = REPO_ROOT
G = 9.80665
GUIDED, LOITER, RTL = 15, 12, 11
NEW_PARAMS = {"ROLL_LIMIT_DEG": 45.0, "AIRSPEED_MIN": 0.01, "AIRSPEED_MAX": 1.0}
OLD_PARAMS = {"LIM_ROLL_CD": 4500.0, "ARSPD_FBW_MIN": 0.01, "ARSPD_FBW_MAX": 1.0}


def _pack(mav, message) -> bytes:
    data = message.pack(mav)
    mav.seq = (mav.seq + 1) % 256
    return data


def euler_roll(q) -> float:
    """Quaternion.get_euler_roll of ArduPilot's AP_Math."""
    return math.atan2(2.0 * (q[0] * q[1] + q[2] * q[3]), 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]))


@dataclasses.dataclass
class FakeAircraft:
    system: int
    north_m: float
    east_m: float
    heading_rad: float
    airspeed_mps: float
    mode: int = LOITER
    bank_rad: float = 0.0
    altitude_m: float = 0.0

    def advance(self, dt_s: float) -> tuple[float, float]:
        """Fly dt_s: a coordinated turn at the bank (GUIDED) or a gentle loiter; returns (vn, ve)."""
        turn = G * math.tan(self.bank_rad) / self.airspeed_mps if self.mode == GUIDED else 0.01
        self.heading_rad = math.remainder(self.heading_rad + turn * dt_s, 2 * math.pi)
        vn, ve = self.airspeed_mps * math.cos(self.heading_rad), self.airspeed_mps * math.sin(self.heading_rad)
        self.north_m += vn * dt_s
        self.east_m += ve * dt_s
        return vn, ve


class FakeArduPlane:
    """Aircraft on one UDP port, ticked in lockstep (TIMESYNC from system 1, component 25)
    or on the wall clock (``lockstep=False``, no TIMESYNC at all).

    Like the bridge, it flies on past the mission's duration while any aircraft is in
    GUIDED (up to ``END_WINDOW_S``) when the mission has an end mode, so the guidance can
    switch them: it stops after the first HEARTBEAT burst with none in GUIDED.
    refuse_end, ignore_end: systems that answer a DO_SET_MODE to any mode but GUIDED with
    FAILED, or not at all (and stay where they are)."""

    END_WINDOW_S = 10.0

    def __init__(self, mission, params=None, refuse_guided=(), lockstep=True, extra_timesync=False,
                 refuse_end=(), ignore_end=(), origin=True) -> None:
        self.hz = mission.rates.guidance_hz
        self.frame = LocalFrame(*mission.home)
        self.origins = {mission.system_id(v.name): mission.ekf_origin(v.name) for v in mission.vehicles}
        self.home_origin = EkfOrigin.at(*mission.home)  # of an aircraft moved to another system id
        self.answer_origin = origin
        self.aircraft = {
            mission.system_id(v.name): FakeAircraft(mission.system_id(v.name), v.north_m, v.east_m,
                                                     v.heading_rad, v.airspeed_mps)
            for v in mission.vehicles
        }
        self.params = dict(NEW_PARAMS if params is None else params)
        self.refuse_guided = set(refuse_guided)
        self.lockstep = lockstep
        self.extra_timesync = extra_timesync
        self.ticks = int(round(mission.duration_s * self.hz))  # the mission's, as the bridge's n_ticks
        self.end_ticks = 0 if mission.end_mode is None else int(round(self.END_WINDOW_S * self.hz))
        self.refuse_end, self.ignore_end = set(refuse_end), set(ignore_end)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.encoders = {sid: apm.MAVLink(None, srcSystem=sid, srcComponent=1) for sid in self.aircraft}
        self.clock = apm.MAVLink(None, srcSystem=1, srcComponent=25)
        self.parser = apm.MAVLink(None)
        self.parser.robust_parsing = True
        self.peer = None
        self.tick = 0
        self.received: list[tuple[int, object]] = []  # (tick, message)
        self.answers: list[int] = []  # ts1 of every lockstep answer
        self.events: dict[int, object] = {}  # tick -> action(fake), run before that tick's burst
        self.started = False  # the first burst went out: what comes after is the lockstep exchange
        self.stopping = False
        self.silent = False  # True: it still hears and obeys, but nothing it sends gets through
        self.thread = threading.Thread(target=self._run, daemon=True)

    # --- wire
    def send(self, data: bytes) -> None:
        if self.peer is not None and not self.silent:
            self.sock.sendto(data, self.peer)

    def _ack(self, sid, msg, command, result) -> bytes:
        header = msg.get_header()
        return _pack(self.encoders[sid], apm.MAVLink_command_ack_message(
            command, result, 0, 0, header.srcSystem, header.srcComponent))

    def _burst(self) -> bytes:
        t_ms = int(round(self.tick * 1000 / self.hz))
        out = []
        for sid, a in self.aircraft.items():
            vn, ve = a.advance(1.0 / self.hz) if self.tick else (a.airspeed_mps * math.cos(a.heading_rad),
                                                                  a.airspeed_mps * math.sin(a.heading_rad))
            mav = self.encoders[sid]
            if self.tick % int(self.hz) == 0:
                out.append(_pack(mav, apm.MAVLink_heartbeat_message(
                    apm.MAV_TYPE_FIXED_WING, apm.MAV_AUTOPILOT_ARDUPILOTMEGA, 0x99, a.mode, apm.MAV_STATE_ACTIVE, 3)))
            if self.tick == 0:  # home set at boot: ArduPilot sends its origin then (AP_AHRS::set_home)
                out += self._origin_message(sid)
            out.append(self._local_position(sid, t_ms, a.north_m, a.east_m, a.altitude_m, vn, ve))
            out.append(_pack(mav, apm.MAVLink_attitude_message(t_ms, a.bank_rad, 0.0, a.heading_rad, 0.0, 0.0, 0.0)))
            out.append(_pack(mav, apm.MAVLink_vfr_hud_message(a.airspeed_mps, a.airspeed_mps, 0, 0, a.altitude_m, 0.0)))
        if self.extra_timesync:  # the autopilot's own request: never a tick
            out.append(_pack(self.encoders[1], apm.MAVLink_timesync_message(0, 777)))
        if self.lockstep:
            out.append(_pack(self.clock, apm.MAVLink_timesync_message(0, t_ms * 1_000_000)))
        return b"".join(out)

    def _origin(self, sid) -> EkfOrigin:
        return self.origins.get(sid, self.home_origin)

    def _origin_message(self, sid) -> list[bytes]:
        """GPS_GLOBAL_ORIGIN of ``sid`` (none with ``origin=False``)."""
        o = self._origin(sid)
        if not self.answer_origin:
            return []
        return [_pack(self.encoders[sid], apm.MAVLink_gps_global_origin_message(o.lat_e7, o.lon_e7, o.alt_mm, 0))]

    def _local_position(self, sid, t_ms, north_m, east_m, altitude_m, vn, ve) -> bytes:
        x, y, z, vx, vy = local_about_origin(self.frame, self._origin(sid), north_m, east_m, altitude_m, vn, ve)
        return _pack(self.encoders[sid], apm.MAVLink_local_position_ned_message(t_ms, x, y, z, vx, vy, 0.0))

    # --- what ArduPlane does with what comes in
    def _handle(self, msg) -> bool:
        """Answer one message; True if it was the lockstep answer to this tick."""
        if self.started:
            self.received.append((self.tick, msg))
        kind = msg.get_type()
        if kind == "TIMESYNC":
            if msg.tc1 != 0:
                self.answers.append(msg.ts1)
            return msg.tc1 == int(round(self.tick * 1000 / self.hz)) * 1_000_000
        sid = getattr(msg, "target_system", None)
        a = self.aircraft.get(sid)
        if a is None:
            return False
        mav = self.encoders[sid]
        if kind == "PARAM_REQUEST_READ" and msg.param_id in self.params:
            self.send(_pack(mav, apm.MAVLink_param_value_message(
                msg.param_id.encode(), self.params[msg.param_id], apm.MAV_PARAM_TYPE_REAL32, len(self.params), 0)))
        elif kind == "COMMAND_LONG" and msg.command == apm.MAV_CMD_DO_SET_MODE and int(msg.param2) != GUIDED \
                and sid in self.ignore_end:
            pass
        elif kind == "COMMAND_LONG" and msg.command == apm.MAV_CMD_DO_SET_MODE:
            refused = self.refuse_guided if int(msg.param2) == GUIDED else self.refuse_end
            ok = int(msg.param1) & apm.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and sid not in refused
            if ok:
                a.mode = int(msg.param2)
            self.send(self._ack(sid, msg, msg.command, apm.MAV_RESULT_ACCEPTED if ok else apm.MAV_RESULT_FAILED))
        elif kind == "COMMAND_LONG" and msg.command == apm.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == 49:
            self.send(self._ack(sid, msg, msg.command, apm.MAV_RESULT_ACCEPTED))
            for packet in self._origin_message(sid):
                self.send(packet)
        elif kind == "COMMAND_LONG":
            known = msg.command == apm.MAV_CMD_SET_MESSAGE_INTERVAL
            result = apm.MAV_RESULT_ACCEPTED if known else apm.MAV_RESULT_UNSUPPORTED
            self.send(self._ack(sid, msg, msg.command, result))
        elif kind == "SET_MODE" and sid not in self.refuse_guided:
            a.mode = msg.custom_mode  # current ArduPlane sends no COMMAND_ACK for SET_MODE
        elif kind == "COMMAND_INT":
            self.send(self._ack(sid, msg, msg.command, self._guided_command(a, msg)))
        elif kind == "SET_ATTITUDE_TARGET" and a.mode == GUIDED:
            inverted = msg.type_mask ^ 0xFF
            if inverted & 0b10000001 or inverted & 0b10000111 == 0b10000000:
                limit = math.radians(self.params.get("ROLL_LIMIT_DEG", self.params.get("LIM_ROLL_CD", 0) / 100))
                a.bank_rad = max(-limit, min(limit, euler_roll(msg.q)))
        return False

    def _guided_command(self, a: FakeAircraft, msg) -> int:
        if msg.command not in (apm.MAV_CMD_GUIDED_CHANGE_SPEED, apm.MAV_CMD_GUIDED_CHANGE_ALTITUDE):
            return apm.MAV_RESULT_UNSUPPORTED
        if a.mode != GUIDED:
            return apm.MAV_RESULT_FAILED
        if msg.command == apm.MAV_CMD_GUIDED_CHANGE_SPEED:
            if int(msg.param1) != apm.SPEED_TYPE_AIRSPEED:
                return apm.MAV_RESULT_DENIED
            lo = self.params.get("AIRSPEED_MIN", self.params.get("ARSPD_FBW_MIN"))
            hi = self.params.get("AIRSPEED_MAX", self.params.get("ARSPD_FBW_MAX"))
            if not lo <= msg.param2 <= hi:
                return apm.MAV_RESULT_FAILED
            a.airspeed_mps = msg.param2
            return apm.MAV_RESULT_ACCEPTED
        if msg.z in (0.0, -1.0):
            return apm.MAV_RESULT_DENIED
        a.altitude_m = msg.z
        return apm.MAV_RESULT_ACCEPTED

    def _drain(self, until_s: float) -> bool:
        """Handle what comes until ``until_s`` (wall); True once this tick's answer came."""
        while time.monotonic() < until_s:
            try:
                data, peer = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            self.peer = peer
            answered = False
            for msg in self.parser.parse_buffer(data) or []:
                answered |= self._handle(msg) if msg.get_type() != "BAD_DATA" else False
            if answered and self.lockstep:
                return True
        return False

    def _run(self) -> None:
        deadline = time.monotonic() + 10.0
        while self.peer is None and time.monotonic() < deadline:  # the client speaks first
            self._drain(time.monotonic() + 0.05)
        for tick in range(self.ticks + 1 + self.end_ticks):  # tick `ticks` is the mission's end
            self.tick = tick
            if self.stopping:
                return
            if self.tick in self.events:
                self.events[self.tick](self)
            if self.silent:  # no ticks, no answers: it flies on the wall clock and obeys what it hears
                self._drain(time.monotonic() + 1.0 / self.hz)
                continue
            self.send(self._burst())
            self.started = True
            if tick >= self.ticks and self.end_ticks and tick % int(self.hz) == 0 \
                    and all(a.mode != GUIDED for a in self.aircraft.values()):
                return  # the end's HEARTBEATs are out
            if self.lockstep and not self._drain(time.monotonic() + 5.0):
                return  # the client stopped answering
            if not self.lockstep:
                self._drain(time.monotonic() + 1.0 / self.hz)

    def start(self) -> FakeArduPlane:
        self.thread.start()
        return self

    def join(self) -> None:
        self.stopping = True
        self.thread.join(timeout=30)
        self.sock.close()

    def sent(self, kind: str, system: int | None = None) -> list[tuple[int, object]]:
        """(tick, message) of every ``kind`` the client sent (to ``system``)."""
        return [(k, m) for k, m in self.received if m.get_type() == kind
                and (system is None or getattr(m, "target_system", None) == system)]


def short_paper_mission(duration_s: float = 3.0):
    mission = load_mission(ROOT / "missions" / "paper_example.toml")
    return dataclasses.replace(mission, duration_s=duration_s)


def fly(mission, fake: FakeArduPlane, out: Path | None = None, **kwargs) -> GuidanceClient:
    client = GuidanceClient(mission, f"udpout:127.0.0.1:{fake.port}", out, **kwargs)
    fake.start()
    try:
        client.run()
    finally:
        fake.join()
    return client


class _Flown:
    """A project vehicle behind the fake: it flies the bank as the coordinated turn
    omega = g tan(phi) / v at the commanded airspeed, the unicycle contract of the bridge."""

    def __init__(self, vehicle) -> None:
        self.vehicle = vehicle
        self.mode = LOITER
        self.bank_rad = 0.0
        self.airspeed_mps = vehicle.state.airspeed_mps
        self.altitude_m = vehicle.state.altitude_m

    def advance(self, dt_s: float) -> None:
        turn = G * math.tan(self.bank_rad) / self.airspeed_mps if self.mode == GUIDED else 0.0
        self.vehicle.command(VehicleCommand(self.airspeed_mps, turn, self.altitude_m))
        self.vehicle.advance(dt_s)


class VehicleArduPlane(FakeArduPlane):
    """The fake with the mission's own vehicles (unicycles fly exactly); ``final`` holds each
    system's last state."""

    def __init__(self, mission, **kwargs) -> None:
        super().__init__(mission, **kwargs)
        self.vehicles = build_vehicles(mission)
        self.aircraft = {mission.system_id(v.name): _Flown(vehicle)
                         for v, vehicle in zip(mission.vehicles, self.vehicles, strict=True)}

    def _burst(self) -> bytes:
        t_ms = int(round(self.tick * 1000 / self.hz))
        out = []
        for sid, a in self.aircraft.items():
            if self.tick:
                a.advance(1.0 / self.hz)
            s, mav = a.vehicle.state, self.encoders[sid]
            if self.tick % int(self.hz) == 0:
                out.append(_pack(mav, apm.MAVLink_heartbeat_message(
                    apm.MAV_TYPE_FIXED_WING, apm.MAV_AUTOPILOT_ARDUPILOTMEGA, 0x99, a.mode, apm.MAV_STATE_ACTIVE, 3)))
            if self.tick == 0:
                out += self._origin_message(sid)
            out.append(self._local_position(sid, t_ms, s.north_m, s.east_m, s.altitude_m, s.velocity_north_mps,
                                            s.velocity_east_mps))
            out.append(_pack(mav, apm.MAVLink_attitude_message(t_ms, s.bank_rad, 0.0, s.heading_rad, 0.0, 0.0, 0.0)))
            out.append(_pack(mav, apm.MAVLink_vfr_hud_message(s.airspeed_mps, s.ground_speed_mps, 0, 0,
                                                              s.altitude_m, 0.0)))
        out.append(_pack(self.clock, apm.MAVLink_timesync_message(0, t_ms * 1_000_000)))
        return b"".join(out)

    def join(self) -> None:
        super().join()
        for vehicle in self.vehicles:
            vehicle.close()
