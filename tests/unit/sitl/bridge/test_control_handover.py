"""Control hand-over (sitl/bridge/control.py, docs/security.md): an aircraft is steered by
the peer that last selected GUIDED for it. A ground station taking it out of GUIDED is the
explicit hand-over: nobody steers it there; whoever selects GUIDED again holds it, and the
first holder's targets and steering commands are refused from then on. With a signing
key, the ground station signs with pymavlink's own signer (as MAVProxy does) and sees the
bridge's telemetry verified; a peer without the key takes nothing over."""

import socket

import numpy as np
import pytest
from scripted import GUIDED, RTL, ScriptedClient, change_speed, roll_target, set_mode

from aircraft import Unicycle
from contract import envelope_for
from contract.wire import Mode, Signer, encoder, key_from_passphrase, mavlink, pack, wall_stamp
from sitl.arduplane import read_attitude_target
from sitl.bridge import Bridge, BridgeConfig
from sitl.records import load_truth

KEY = key_from_passphrase("handover-passphrase")
C172 = envelope_for("c172p")
HANDOVER_S = 1.0  # the ground station selects GUIDED for system 1 here
RTL_S = 0.5  # ... having switched it to RTL here


def wire_roll(roll_rad):
    """The bank the bridge flies for roll_target(roll_rad): its float32 quaternion's roll."""
    [message] = encoder(254).parse_buffer(pack(encoder(255), roll_target(1, roll_rad)))
    return read_attitude_target(message).roll_rad


class SignedClient(ScriptedClient):
    """A scripted client that signs every packet with ``key``."""

    def __init__(self, port, script, key):
        super().__init__(port, script)
        self._signer = Signer(key)

    def encode(self, message):
        return self._signer.sign(super().encode(message))


class GroundStation:
    """A second peer: pymavlink packs (and, with a key, signs) what it sends; it keeps what it hears."""

    def __init__(self, port, key=None):
        self.address = ("127.0.0.1", port)
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.bind(("127.0.0.1", 0))
        self.socket.setblocking(False)
        # not the scripted client's (255, 190): one signed stream per (system, component, link id)
        self.mav = mavlink.MAVLink(None, srcSystem=254, srcComponent=mavlink.MAV_COMP_ID_MISSIONPLANNER)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = wall_stamp()  # pymavlink's setup_signing default
        self.heard: list[bytes] = []

    def send(self, *messages):
        self.socket.sendto(b"".join(m.pack(self.mav) for m in messages), self.address)

    def drain(self):
        while True:
            try:
                self.heard.append(self.socket.recv(65535))
            except BlockingIOError:
                return


def fly_handover(tmp_path, key):
    """Client in GUIDED rolling right on both aircraft; the ground station takes system 1
    to RTL at RTL_S, selects GUIDED at HANDOVER_S and rolls it left from then on."""
    vehicles = [Unicycle(f"u{i}", airspeed_mps=40.0, physics_dt_s=0.05, envelope=C172) for i in range(2)]
    bridge = Bridge(vehicles, BridgeConfig(duration_s=2.0, bind_port=0, lockstep_timeout_s=1.0, out_dir=tmp_path),
                    signing_key=key)
    station = GroundStation(bridge.port, key)
    intruder = GroundStation(bridge.port)  # no key: with signing on, nothing it sends counts

    def script(time_s, view):
        station.drain()
        if abs(time_s - RTL_S) < 1e-9:
            station.send(set_mode(1, RTL))
        if time_s >= HANDOVER_S - 1e-9:
            station.send(*([set_mode(1, GUIDED)] if abs(time_s - HANDOVER_S) < 1e-9 else []), roll_target(1, -0.2))
            if key is not None:
                intruder.send(set_mode(1, GUIDED), roll_target(1, 0.5))
        selects = [set_mode(sid, GUIDED) for sid in (1, 2)] if time_s == 0.0 else []
        return [*selects, roll_target(1, 0.3), roll_target(2, 0.3), change_speed(1, 41.0)]

    client = (ScriptedClient(bridge.port, script) if key is None else SignedClient(bridge.port, script, key)).start()
    try:
        result = bridge.run()
    finally:
        bridge.close()
    client.join()
    station.drain()
    station.socket.close()
    intruder.socket.close()
    return result, load_truth(tmp_path / "truth.npz"), station


@pytest.mark.sitl
@pytest.mark.parametrize("key", [None, KEY], ids=["unsigned", "signed"])
def test_a_ground_station_takes_an_aircraft_over_by_selecting_guided(tmp_path, key):
    result, truth, station = fly_handover(tmp_path, key)
    t = truth.time_s
    # a truth row at t shows what was commanded in the tick before: windows keep off the edges
    before = (t > 0.05) & (t <= RTL_S + 1e-9)
    in_rtl = (t > RTL_S + 0.05) & (t <= HANDOVER_S + 1e-9)
    after = t > HANDOVER_S + 0.05
    assert np.all(truth.flown_bank_rad[before, 0] == wire_roll(0.3))
    assert np.all(truth.mode[in_rtl, 0] == int(Mode.RTL))
    assert np.all(truth.mode[after, 0] == int(Mode.GUIDED))
    assert np.all(truth.flown_bank_rad[after, 0] == wire_roll(-0.2))  # the station's, not the client's
    assert np.all(truth.flown_bank_rad[t > 0.05, 1] == wire_roll(0.3))  # system 2 stays the client's
    counters = result.counters
    ticks_after = 20  # 1.0 s .. 1.95 s at 20 Hz
    assert counters.ignored["not_in_control"] == ticks_after + ticks_after  # the client's roll and speed
    assert counters.command_results["TEMPORARILY_REJECTED"] == ticks_after
    assert counters.ignored["not_guided"] == 10  # the client's rolls while in RTL (0.5 .. 0.95 s)
    if key is not None:
        assert counters.ignored["unsigned"] == 2 * ticks_after  # the intruder's SET_MODE and roll
        # the station, signing and verifying as MAVProxy does, heard telemetry and verified all of it
        receiver = mavlink.MAVLink(None)
        receiver.signing.secret_key = key
        receiver.signing.timestamp = wall_stamp()
        receiver.robust_parsing = True
        parsed = [m for data in station.heard for m in receiver.parse_buffer(data) or ()]
        assert parsed and all(m.get_type() != "BAD_DATA" for m in parsed)
        assert receiver.signing.goodsig_count == len(parsed) and receiver.signing.badsig_count == 0


@pytest.mark.sitl
def test_nobody_steers_an_aircraft_started_in_guided_until_someone_selects_it(tmp_path):
    # speaking first takes nothing: targets to an aircraft nobody selected GUIDED for are refused
    vehicles = [Unicycle("u0", airspeed_mps=40.0, physics_dt_s=0.05, envelope=C172)]
    config = BridgeConfig(duration_s=1.0, bind_port=0, lockstep_timeout_s=1.0, out_dir=tmp_path,
                          start_modes=("GUIDED",))
    bridge = Bridge(vehicles, config)

    def script(time_s, view):
        return ([set_mode(1, GUIDED)] if abs(time_s - 0.5) < 1e-9 else []) + [roll_target(1, 0.3)]

    client = ScriptedClient(bridge.port, script).start()
    try:
        result = bridge.run()
    finally:
        bridge.close()
    client.join()
    assert result.counters.ignored["not_in_control"] == 10  # ticks 0 .. 0.45 s
    assert result.counters.attitude_targets_flown == 10  # ticks 0.5 .. 0.95 s
