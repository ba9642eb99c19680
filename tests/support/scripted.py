"""A minimal lockstep client of the bridge (docs/mavlink.md), driven by a script.

It is the client side of the contract with no guidance in it: on every tick (the
bridge's ``TIMESYNC(tc1=0, ts1=t)`` from LOCKSTEP_SYSTEM_ID, LOCKSTEP_COMPONENT_ID; a
TIMESYNC from any other component is not a tick) it asks its script what to send, sends
that, then answers ``TIMESYNC(tc1=ts1=t)``. Tests and benchmarks use it to drive a bridge.
"""

from __future__ import annotations

import math
import socket
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from contract.wire import (
    LOCKSTEP_COMPONENT_ID,
    LOCKSTEP_SYSTEM_ID,
    MAX_DATAGRAM_BYTES,
    ROLL_ONLY_TYPE_MASK,
    Mode,
    batch_packets,
    decode_datagram,
    mavlink,
    pack,
)
from sitl.bridge import Bridge, BridgeConfig
from sitl.records import BridgeResult

CLIENT_SYSTEM_ID = 255
CLIENT_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER
_END_QUIET_S = 0.2


@dataclass
class ClientView:
    """What the client has seen so far; handed to the script at each tick.

    latest: (system id, message type) -> the newest message. tick: ticks seen so far.
    """

    latest: dict[tuple[int, str], mavlink.MAVLink_message] = field(default_factory=dict)
    tick: int = 0


#: A script: (tick time in s, view) -> what to send before the answer. MAVLink messages
#: go in one datagram with the answer; ``bytes`` items are sent as raw datagrams first.
Script = Callable[[float, ClientView], Sequence["mavlink.MAVLink_message | bytes"]]


def no_commands(time_s: float, view: ClientView) -> list:
    return []


# ---- what a companion computer sends an ArduPlane (for scripts) ---------------------------

GUIDED, LOITER, RTL, CIRCLE = Mode.GUIDED, Mode.LOITER, Mode.RTL, Mode.CIRCLE


def roll_target(system_id: int, roll_rad: float, mask: int = ROLL_ONLY_TYPE_MASK, pitch_rad: float = 0.0,
                thrust: float = 0.0, body_rates: tuple[float, float, float] = (0.0, 0.0, 0.0),
                ) -> mavlink.MAVLink_message:
    """SET_ATTITUDE_TARGET of the attitude (roll, pitch, yaw 0), rad, with ``mask`` (roll only by default)."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    q = [cr * cp, sr * cp, cr * sp, -sr * sp]
    return mavlink.MAVLink_set_attitude_target_message(0, system_id, 1, mask, q, *body_rates, thrust)


def set_mode(system_id: int, custom_mode: int) -> mavlink.MAVLink_message:
    """SET_MODE to ArduPlane mode ``custom_mode``."""
    return mavlink.MAVLink_set_mode_message(system_id, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode)


def command_int(system_id: int, command: int, *params: float, x: int = 0, y: int = 0, z: float = 0.0,
                frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT) -> mavlink.MAVLink_message:
    """COMMAND_INT ``command`` with params 1-4 (missing ones 0)."""
    p = [*params, 0.0, 0.0, 0.0, 0.0][:4]
    return mavlink.MAVLink_command_int_message(system_id, 1, frame, command, 0, 0, *p, x, y, z)


def command_long(system_id: int, command: int, *params: float) -> mavlink.MAVLink_message:
    """COMMAND_LONG ``command`` with params 1-7 (missing ones 0)."""
    p = [*params, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0][:7]
    return mavlink.MAVLink_command_long_message(system_id, 1, command, 0, *p)


def change_speed(system_id: int, airspeed_mps: float, accel_mps2: float = 0.0) -> mavlink.MAVLink_message:
    """COMMAND_INT MAV_CMD_GUIDED_CHANGE_SPEED of an airspeed (acceleration 0: at once)."""
    return command_int(system_id, mavlink.MAV_CMD_GUIDED_CHANGE_SPEED, mavlink.SPEED_TYPE_AIRSPEED, airspeed_mps,
                       accel_mps2)


class ScriptedClient:
    """Talks to a bridge on ``host:port`` until it has said ``mission end`` or goes quiet.

    answer(tick) decides whether a tick is answered (False: stay silent after the
    script's messages, to test the bridge's lockstep timeout). keep: record every
    message received in :attr:`messages` (tests); False keeps only the latest ones.
    realtime: a real-time bridge sends no TIMESYNC, so each LOCAL_POSITION_NED of
    system 1 is the tick instead, and nothing is answered.
    """

    def __init__(
        self,
        port: int,
        script: Script = no_commands,
        answer: Callable[[int], bool] = lambda tick: True,
        host: str = "127.0.0.1",
        idle_timeout_s: float = 5.0,
        keep: bool = True,
        realtime: bool = False,
    ) -> None:
        self._bridge = (host, port)
        self._script = script
        self._answer = answer
        self._keep = keep
        self._realtime = realtime
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self._socket.bind((host, 0))
        self._socket.settimeout(idle_timeout_s)
        self._mav = mavlink.MAVLink(None, srcSystem=CLIENT_SYSTEM_ID, srcComponent=CLIENT_COMPONENT_ID)
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self.view = ClientView()
        self.messages: list[mavlink.MAVLink_message] = []
        self.datagram_bytes: list[int] = []
        self.ticks_answered = 0
        self.ended = False
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    def encode(self, message: mavlink.MAVLink_message) -> bytes:
        return pack(self._mav, message)

    def send(self, items: Sequence[mavlink.MAVLink_message | bytes]) -> None:
        """Raw ``bytes`` first, one datagram each, then the messages batched."""
        packets = []
        for item in items:
            if isinstance(item, (bytes, bytearray)):
                self._socket.sendto(bytes(item), self._bridge)
            else:
                packets.append(self.encode(item))
        for datagram in batch_packets(packets, MAX_DATAGRAM_BYTES):
            self._socket.sendto(datagram, self._bridge)

    def run(self) -> None:
        """Serve the bridge until ``mission end`` (or no datagram for idle_timeout_s)."""
        try:
            self.send([mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
            )])
            while True:
                try:
                    data = self._socket.recv(65535)
                except TimeoutError:
                    return
                if self._keep:
                    self.datagram_bytes.append(len(data))
                messages = decode_datagram(data)
                for message in self._parser.parse_buffer(data) or () if messages is None else messages:
                    self._on_message(message)
        except BaseException as error:  # surfaced by join()
            self.error = error
        finally:
            self._socket.close()

    def _on_message(self, message: mavlink.MAVLink_message) -> None:
        kind = message.get_type()
        if self._keep:
            self.messages.append(message)
        self.view.latest[(message.get_srcSystem(), kind)] = message
        if kind == "TIMESYNC" and message.tc1 == 0 and self._is_lockstep(message) and not self._realtime:
            tick = self.view.tick
            self.view.tick += 1
            items = list(self._script(message.ts1 * 1e-9, self.view))
            if self._answer(tick):
                items.append(mavlink.MAVLink_timesync_message(message.ts1, message.ts1))
                self.ticks_answered += 1
            self.send(items)
        elif kind == "LOCAL_POSITION_NED" and self._realtime and message.get_srcSystem() == 1:
            self.view.tick += 1
            self.send(list(self._script(message.time_boot_ms * 1e-3, self.view)))
        elif kind == "STATUSTEXT" and message.text == "mission end" and not self.ended:
            # The last burst may span datagrams: read until it has all arrived.
            self.ended = True
            self._socket.settimeout(_END_QUIET_S)

    @staticmethod
    def _is_lockstep(message: mavlink.MAVLink_message) -> bool:
        return (message.get_srcSystem(), message.get_srcComponent()) == (LOCKSTEP_SYSTEM_ID, LOCKSTEP_COMPONENT_ID)

    def start(self) -> ScriptedClient:
        self._thread = threading.Thread(target=self.run, name="scripted-client", daemon=True)
        self._thread.start()
        return self

    def join(self, timeout_s: float = 30.0) -> None:
        assert self._thread is not None
        self._thread.join(timeout_s)
        if self._thread.is_alive():
            raise TimeoutError("scripted client still running")
        if self.error is not None:
            raise self.error

    def of(self, kind: str, system_id: int | None = None) -> list[mavlink.MAVLink_message]:
        """Recorded messages of one type (from one system)."""
        return [
            m for m in self.messages
            if m.get_type() == kind and (system_id is None or m.get_srcSystem() == system_id)
        ]


def fly_scripted(
    vehicles: Sequence,
    config: BridgeConfig,
    script: Script = no_commands,
    answer: Callable[[int], bool] = lambda tick: True,
    observers: Sequence = (),
) -> tuple[BridgeResult, ScriptedClient]:
    """Run a bridge over ``vehicles`` against a scripted client in a thread; both finish."""
    bridge = Bridge(vehicles, config, observers)
    client = ScriptedClient(bridge.port, script, answer, realtime=config.clock == "realtime").start()
    try:
        result = bridge.run()
    finally:
        bridge.close()
    client.join()
    return result, client
