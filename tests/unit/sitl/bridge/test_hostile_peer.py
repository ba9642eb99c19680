"""The hostile MAVLink peer (tests/support/hostile.py, forge.py): what it sends is what it
says it sends, seeded, and a bridge it attacks survives it, counting its garbage as garbage.

Against a bridge without a signing key the peer's well-formed messages are MAVLink like
any other: the last test records what today's bridge acts on (mode changes and
parameters from anyone, as ArduPlane takes them), which signing must stop."""

import os
import threading
from collections import Counter

os.environ.setdefault("MAVLINK20", "1")

import numpy as np
import pytest
from forge import FORGED, GARBAGE, Forge, ForgeConfig, Kind, kinds_of
from hostile import HostileConfig, hostile_peer
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as apm

from aircraft import Unicycle
from contract import envelope_for
from sitl.bridge import Bridge, BridgeConfig
from sitl.records import load_truth

#: The message types each forged kind is sent as.
TYPES = {
    Kind.ATTITUDE_TARGET: {"SET_ATTITUDE_TARGET"},
    Kind.POSITION_TARGET: {"SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT"},
    Kind.COMMAND_LONG: {"COMMAND_LONG"},
    Kind.COMMAND_INT: {"COMMAND_INT"},
    Kind.SET_MODE: {"SET_MODE"},
    Kind.PARAM_SET: {"PARAM_SET"},
    Kind.TIMESYNC_ANSWER: {"TIMESYNC"},
    Kind.SPOOFED_TELEMETRY: {"LOCAL_POSITION_NED", "HEARTBEAT", "VFR_HUD", "ATTITUDE", "WIND"},
}
#: The key a ground station holding the mission's key would verify with.
MISSION_KEY = bytes(range(100, 132))


def parse(data: bytes, key: bytes | None = None) -> tuple[list, int]:
    """(messages, bytes left over) of one datagram by a fresh pymavlink parser, checking
    signatures with ``key`` when given."""
    mav = apm.MAVLink(None, srcSystem=200, srcComponent=1)
    mav.robust_parsing = True
    if key is not None:
        mav.signing.secret_key = key
    return list(mav.parse_buffer(data) or ()), mav.buf_len()


def draw(count: int, **config) -> list[tuple[Kind, bytes]]:
    forge = Forge(ForgeConfig(**config))
    return [forge.next_datagram() for _ in range(count)]


def test_the_same_seed_draws_the_same_datagrams():
    first, again = draw(600, system_ids=(1, 2), seed=7), draw(600, system_ids=(1, 2), seed=7)
    assert first == again
    assert draw(600, system_ids=(1, 2), seed=8) != first
    forge = Forge(ForgeConfig(system_ids=(1, 2), seed=7))
    for _ in range(600):
        forge.next_datagram()
    assert forge.sent == {k.value: n for k, n in Counter(kind for kind, _ in first).items()} | {"replay": 0}
    assert sum(forge.sent.values()) == 600


def test_forged_messages_are_well_formed_and_garbage_is_not():
    seen: dict[Kind, set[str]] = {}
    for kind, data in draw(3000, system_ids=(1, 2, 3), seed=3):
        messages, left = parse(data)
        types = [m.get_type() for m in messages]
        if kind in GARBAGE:
            # no message of a known type comes out of it: BAD_DATA, a partial frame, or (random
            # bytes that happen to hold a start byte and a header) a message id no dialect has,
            # whose CRC no parser can check
            assert all(t == "BAD_DATA" or t.startswith("UNKNOWN_") for t in types) and (types or left), kind
            continue
        assert len(messages) == 1 and left == 0, (kind, types)  # one whole packet, its CRC valid
        assert types[0] in TYPES[kind]
        seen.setdefault(kind, set()).add(types[0])
        message = messages[0]
        if kind is Kind.SPOOFED_TELEMETRY:
            assert (message.get_srcSystem(), message.get_srcComponent()) in {(1, 1), (2, 1), (3, 1)}
        elif kind is not Kind.TIMESYNC_ANSWER:
            assert message.target_system in {0, 1, 2, 3}
    assert seen == TYPES  # every kind and message type drawn
    assert set(TYPES) == FORGED


def test_bad_signature_signs_with_a_key_that_is_not_the_missions():
    forge = Forge(ForgeConfig(system_ids=(1,), seed=5, bad_signature=True))
    datagrams = [forge.next_datagram() for _ in range(400)]
    forged = [(k, d) for k, d in datagrams if k in FORGED]
    assert forge.signed == len(forged) > 0
    for _, data in forged:
        assert data[2] & apm.MAVLINK_IFLAG_SIGNED  # incompat_flags: signed, 13 bytes of signature
        verified, _ = parse(data, key=forge.config.wrong_key)
        assert [m.get_type() for m in verified] != ["BAD_DATA"]  # a real signature, of the wrong key
        refused, _ = parse(data, key=MISSION_KEY)
        assert [m.get_type() for m in refused] == ["BAD_DATA"]
        assert "signature" in refused[0].reason.lower()


def test_replays_are_packets_captured_or_given():
    given = bytes(apm.MAVLink_heartbeat_message(1, 3, 217, 15, 4, 3).pack(apm.MAVLink(None, 1, 1)))
    forge = Forge(ForgeConfig(system_ids=(1,), seed=2, kinds=(Kind.REPLAY,), replays=(given,)))
    assert {forge.next_datagram() for _ in range(5)} == {(Kind.REPLAY, given)}
    # nothing captured or given: a replay-only peer sends garbage until it has heard something
    empty = Forge(ForgeConfig(system_ids=(1,), seed=2, kinds=(Kind.REPLAY,)))
    assert empty.next_datagram()[0] is Kind.RANDOM_BYTES
    tick = bytes(apm.MAVLink_timesync_message(0, 5_000_000_000).pack(apm.MAVLink(None, 1, apm.MAV_COMP_ID_USER1)))
    empty.capture(given + tick)
    assert empty.captured == 2 and empty.last_tick_ns == 5_000_000_000
    assert empty.next_datagram()[1] in {given, tick}


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"targets": (("10.0.0.1", 14560),)}, "loopback only"),
        ({"targets": ()}, "at least one"),
        ({"targets": (("127.0.0.1", 0),)}, "UDP port"),
        ({"targets": (("127.0.0.1", 14560),), "rate_hz": 0.0}, "rate_hz"),
    ],
)
def test_a_bad_hostile_config_is_refused(config, message):
    with pytest.raises(ValueError, match=message):
        HostileConfig(**config)


def test_bad_forge_configs_are_refused():
    with pytest.raises(ValueError, match="system ids"):
        ForgeConfig(system_ids=(0,))
    with pytest.raises(ValueError, match="32 bytes"):
        ForgeConfig(wrong_key=b"short")
    with pytest.raises(ValueError, match="unknown hostile kinds"):
        kinds_of(["random_bytes", "teleport"])
    assert kinds_of(["replay"]) == (Kind.REPLAY,)


def test_the_peer_sends_what_it_counts_to_its_targets():
    sinks = [mavutil.mavlink_connection("udpin:127.0.0.1:0") for _ in range(2)]
    try:
        targets = [("127.0.0.1", sink.port.getsockname()[1]) for sink in sinks]
        peer = hostile_peer(targets, (1,), seed=4)
        assert peer.address[0] == "127.0.0.1"
        sent = peer.send(40)
        peer.stop()
        assert sum(sent.values()) == 40
        received = [len(_drain(sink)) for sink in sinks]
        assert received == [20, 20]  # in turn, one datagram each
    finally:
        for sink in sinks:
            sink.close()


def test_the_peer_runs_in_a_thread_until_stopped():
    sink = mavutil.mavlink_connection("udpin:127.0.0.1:0")
    target = ("127.0.0.1", sink.port.getsockname()[1])
    try:
        peer = hostile_peer([target], (1,), seed=4, rate_hz=500.0)
        with pytest.raises(RuntimeError, match="already running"), peer:
            peer.start()  # a second time
        _drain(sink, 0.2)
        peer = hostile_peer([target], (1,), seed=4, rate_hz=500.0)
        peer.start()
        received = _drain(sink, 10.0, limit=21)  # its greeting and 20 datagrams, however slow this machine is
        sent = peer.stop()
        received += _drain(sink, 0.2)
        assert len(received) == 1 + sum(sent.values()) >= 21  # the greeting, then each datagram counted
    finally:
        sink.close()


def _drain(conn, timeout_s: float = 0.5, limit: int | None = None) -> list[bytes]:
    """The datagrams that reach ``conn`` until none comes for ``timeout_s`` or ``limit`` have."""
    conn.port.settimeout(timeout_s)
    out: list[bytes] = []
    while limit is None or len(out) < limit:
        try:
            data, _ = conn.port.recvfrom(65535)
        except OSError:
            break
        out.append(data)
    return out


# ---- against a bridge --------------------------------------------------------------


def unicycle(name: str, east_m: float) -> Unicycle:
    return Unicycle(name, 0.0, east_m, 0.0, 40.0, 300.0, envelope=envelope_for("c172p"), physics_dt_s=0.01)


#: What cannot take control from a ground station that holds it: garbage, steering,
#: lockstep answers, spoofed telemetry and replays (no mode changes, no parameters).
NO_TAKEOVER = (Kind.RANDOM_BYTES, Kind.TRUNCATED, Kind.CORRUPTED, Kind.ATTITUDE_TARGET, Kind.POSITION_TARGET,
               Kind.TIMESYNC_ANSWER, Kind.SPOOFED_TELEMETRY, Kind.REPLAY)


def run_bridge_under_attack(tmp_path, duration_s: float, per_tick: int, kinds=tuple(Kind), lockstep_timeout_s=20.0,
                            first_tick: int = 1, startup_timeout_s=20.0):
    """A lockstep bridge with two unicycles starting in GUIDED, a ground station that
    selects GUIDED for both at its first tick, steers them level and answers every tick,
    and a hostile peer that greets the bridge, then sends ``per_tick`` datagrams of
    ``kinds`` at every tick from ``first_tick`` on, just before the ground station's
    (driven from the tick, not the wall clock). From its first tick the ground station
    holds control. Returns (the bridge's result, the peer's counts, the peer)."""
    bridge = Bridge([unicycle("a", 0.0), unicycle("b", 100.0)],
                    BridgeConfig(duration_s=duration_s, bind_port=0, out_dir=tmp_path,
                                 startup_timeout_s=startup_timeout_s, lockstep_timeout_s=lockstep_timeout_s,
                                 start_modes=("GUIDED", "GUIDED")))
    outcome: dict = {}
    thread = threading.Thread(target=lambda: outcome.update(result=bridge.run()), daemon=True)
    thread.start()
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{bridge.port}", source_system=254, source_component=191,
                                      dialect="ardupilotmega")
    conn.mav.heartbeat_send(apm.MAV_TYPE_GCS, apm.MAV_AUTOPILOT_INVALID, 0, 0, apm.MAV_STATE_ACTIVE)
    peer = hostile_peer([("127.0.0.1", bridge.port)], (1, 2), seed=11, kinds=kinds)
    peer.greet()
    tick = 0
    try:
        while thread.is_alive():
            message = conn.recv_match(type="TIMESYNC", blocking=True, timeout=0.2)
            if message is None or message.tc1 != 0 or message.get_srcComponent() != apm.MAV_COMP_ID_USER1:
                continue
            peer.send(per_tick if tick >= first_tick else 0)
            if tick == 0:  # only the peer that selects GUIDED steers (sitl/bridge/control.py)
                for system in (1, 2):
                    conn.mav.set_mode_send(system, apm.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 15)
            tick += 1
            for system in (1, 2):  # level wings, as a guidance holding its place would
                conn.mav.set_attitude_target_send(0, system, 1, 0xC6, [1.0, 0.0, 0.0, 0.0], 0, 0, 0, 0)
            conn.mav.timesync_send(message.ts1, message.ts1)
    finally:
        sent = peer.stop()
        conn.close()
        thread.join(30.0)
    assert "result" in outcome, "the bridge did not finish"
    return outcome["result"], sent, peer


@pytest.mark.sitl
def test_a_bridge_under_attack_flies_on_and_counts_the_garbage(tmp_path):
    result, sent, peer = run_bridge_under_attack(tmp_path, duration_s=20.0, per_tick=5, kinds=NO_TAKEOVER)
    counters = result.counters
    assert result.ticks == 400 and result.sim_time_s == pytest.approx(20.0)  # every tick flown
    garbage_sent = sum(sent[k.value] for k in GARBAGE)
    assert garbage_sent > 500 and peer.forge.captured > 0 and sent["replay"] > 100
    # every garbage datagram is counted at least once (pymavlink splits some into several
    # BAD_DATA), as garbage or, for an unknown message id in random bytes, as unsupported
    assert counters.ignored["garbage"] + counters.ignored["unsupported"] >= garbage_sent
    assert counters.ignored["garbage"] >= sent["truncated"] + sent["corrupted"]
    # the ground station holds control from its first answer: every tick is its, each of
    # its targets is flown and none of the peer's, which are refused
    assert counters.lockstep_answers == result.ticks
    assert counters.attitude_targets_flown == 2 * result.ticks
    assert counters.ignored["not_in_control"] >= sent["set_attitude_target"] + sent["set_position_target"]
    assert counters.mode_changes == 0
    truth = load_truth(tmp_path / "truth.npz")
    assert np.abs(truth.bank_rad).max() == 0.0 and np.abs(truth.turn_rate_rps).max() == 0.0  # flown level


@pytest.mark.sitl
def test_what_a_bridge_without_a_key_acts_on(tmp_path):
    # without a key, mode changes and parameters are taken from anyone, as ArduPlane takes
    # them, and a peer that selects GUIDED holds the aircraft (sitl/bridge/control.py): what
    # signing stops. How often the peer's selection wins the race with the ground station's
    # depends on timing, so only the bridge's survival and the mode changes are asserted
    result, sent, _ = run_bridge_under_attack(tmp_path, duration_s=10.0, per_tick=5, lockstep_timeout_s=0.2)
    counters = result.counters
    assert result.ticks == 200
    modes = [e for e in result.events if e.kind == "mode"]
    assert counters.mode_changes == len(modes) > 0
    assert counters.command_results.get("ACCEPTED", 0) > 0
    print(f"hostile sent {sent}; bridge ignored {counters.ignored}; results {counters.command_results}; "
          f"mode changes {counters.mode_changes}; attitude targets flown {counters.attitude_targets_flown} of "
          f"{counters.attitude_targets_received}; lockstep answers {counters.lockstep_answers}, timeouts "
          f"{counters.lockstep_timeouts}")


@pytest.mark.sitl
def test_steering_first_takes_no_control_only_selecting_guided_does(tmp_path):
    # the peer's SET_ATTITUDE_TARGETs reach the bridge before the ground station's first
    # answer and its selection of GUIDED: none is flown, since control goes only to the
    # peer that selects GUIDED (sitl/bridge/control.py), never to whoever steers first
    result, sent, _ = run_bridge_under_attack(tmp_path, duration_s=1.0, per_tick=2, kinds=(Kind.ATTITUDE_TARGET,),
                                              lockstep_timeout_s=0.05, first_tick=0, startup_timeout_s=0.5)
    counters = result.counters
    assert sent["set_attitude_target"] > 0
    assert counters.ignored["not_in_control"] >= sent["set_attitude_target"]
    assert counters.attitude_targets_flown > 0  # the ground station's, once it selected GUIDED
    assert np.abs(load_truth(tmp_path / "truth.npz").bank_rad).max() == 0.0  # the peer's roll was never flown


def test_a_hostile_peer_is_retargeted_before_it_starts_and_only_at_loopback():
    peer = hostile_peer([("127.0.0.1", 9)], [1], seed=3)
    try:
        peer.retarget([("127.0.0.1", 10), ("127.0.0.1", 11)])
        assert peer.config.targets == (("127.0.0.1", 10), ("127.0.0.1", 11))
        with pytest.raises(ValueError, match="loopback only"):
            peer.retarget([("192.0.2.1", 10)])
        peer.start()
        with pytest.raises(RuntimeError, match="before it starts"):
            peer.retarget([("127.0.0.1", 12)])
    finally:
        peer.stop()
