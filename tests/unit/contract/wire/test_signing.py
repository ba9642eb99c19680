"""MAVLink 2 signing (docs/security.md): the signer and verifier against pymavlink's own,
every reason a packet is dropped, the key file, the refusal to bind beyond loopback without
a key, and a bridge with a key that flies only signed packets and whose telemetry a
ground station with the key verifies."""

import hashlib
import json
import socket
import stat

import numpy as np
import pytest
from scripted import GUIDED, RTL, ScriptedClient, roll_target, set_mode

from aircraft import Unicycle
from contract import envelope_for
from contract.wire import (
    NEW_STREAM_WINDOW,
    KeyFileError,
    Mode,
    Signer,
    Verifier,
    check_exposure,
    decode_datagram,
    encoder,
    framer,
    key_from_passphrase,
    mavlink,
    pack,
    read_key_file,
    unsigned,
    wall_stamp,
)
from guidance.mission import MissionError
from sitl.bridge import Bridge, BridgeConfig
from sitl.cli import main
from sitl.mission import load_mission
from sitl.records import load_truth
from sitl.runs import KEY_NAME, run_mission

from helpers import SIGNING_STAMP as STAMP
from helpers import pymavlink_receiver, pymavlink_sender, quick_mission, short_mission

KEY = key_from_passphrase("test-passphrase-0123")
OTHER_KEY = key_from_passphrase("another-passphrase-99")
C172 = envelope_for("c172p")


def attitude_packet(system_id=3, time_boot_ms=1000):
    return pack(encoder(system_id), mavlink.MAVLink_attitude_message(time_boot_ms, 0.1, -0.2, 0.3, 0.01, 0.02, 0.03))


# ---- the wire format against pymavlink's -----------------------------------------------


def test_our_signed_packets_pass_pymavlink_s_check_and_keep_their_fields():
    signer = Signer(KEY, now=lambda: STAMP)
    receiver = pymavlink_receiver(KEY)
    [message] = receiver.parse_buffer(signer.sign(attitude_packet()))
    assert receiver.signing.goodsig_count == 1 and receiver.signing.badsig_count == 0
    assert message.get_signed() and message.get_type() == "ATTITUDE" and message.get_srcSystem() == 3
    assert (message.time_boot_ms, message.roll, message.yawspeed) == (1000, pytest.approx(0.1), pytest.approx(0.03))


def test_pymavlink_refuses_our_packets_signed_with_another_key():
    receiver = pymavlink_receiver(OTHER_KEY)
    receiver.robust_parsing = True
    parsed = receiver.parse_buffer(Signer(KEY, now=lambda: STAMP).sign(attitude_packet())) or []
    assert [m.get_type() for m in parsed] == ["BAD_DATA"] and receiver.signing.badsig_count == 1


def test_pymavlink_s_signed_packets_pass_our_check_and_decode_fast():
    sender = pymavlink_sender(KEY)
    data = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(sender)
    data += mavlink.MAVLink_timesync_message(5, 7).pack(sender)
    verifier = Verifier(KEY, now=lambda: STAMP)
    kept = verifier.check(data)
    assert kept == data and verifier.accepted == 2 and sum(verifier.dropped.values()) == 0
    messages = decode_datagram(kept)  # the fast decoder takes signed frames too
    assert [m.get_type() for m in messages] == ["HEARTBEAT", "TIMESYNC"]
    assert messages[1].tc1 == 5 and messages[1].ts1 == 7 and messages[1].get_signed()


def test_the_signature_is_the_specification_s_sha256_over_the_frame():
    # signature = first 6 bytes of SHA-256(key + header + payload + CRC + link id + timestamp)
    packet = Signer(KEY, now=lambda: STAMP, link_id=7).sign(attitude_packet())
    assert packet[2] & 0x01  # incompat flag: signed
    assert packet[-13] == 7 and int.from_bytes(packet[-12:-6], "little") == STAMP
    assert packet[-6:] == hashlib.sha256(KEY + packet[:-6]).digest()[:6]


def test_signing_then_removing_the_signature_gives_the_packet_back():
    packet = attitude_packet()
    assert unsigned(Signer(KEY).sign(packet)) == packet
    assert unsigned(packet) == packet


def test_timestamps_increase_strictly_even_when_the_clock_stands_still():
    signer = Signer(KEY, now=lambda: STAMP)
    stamps = [int.from_bytes(signer.sign(attitude_packet())[-12:-6], "little") for _ in range(5)]
    assert stamps == [STAMP + k for k in range(5)]


def test_only_unsigned_mavlink2_frames_can_be_signed():
    signer = Signer(KEY)
    with pytest.raises(ValueError, match="only an unsigned MAVLink 2 frame"):
        signer.sign(signer.sign(attitude_packet()))
    with pytest.raises(ValueError, match="only an unsigned MAVLink 2 frame"):
        signer.sign(b"\xfe\x00garbage")
    with pytest.raises(ValueError, match="32 bytes"):
        Signer(b"short")


# ---- what is dropped, by reason ---------------------------------------------------------


def test_unsigned_badly_signed_replayed_and_garbage_are_dropped_by_reason():
    verifier = Verifier(KEY, now=lambda: STAMP)
    good = Signer(KEY, now=lambda: STAMP).sign(attitude_packet())
    tampered = bytearray(good)
    tampered[12] ^= 0x01  # one payload bit
    forged = Signer(OTHER_KEY, now=lambda: STAMP + 10).sign(attitude_packet(system_id=4))
    mavlink1 = b"\xfe\x09\x00\xff\xbe\x00" + bytes(9) + b"\x00\x00"
    data = attitude_packet() + bytes(tampered) + forged + good + good + mavlink1 + b"\x00\x01junk"
    kept = verifier.check(data)
    assert kept == good
    assert verifier.dropped == {"unsigned": 2, "bad_signature": 2, "replayed": 1, "garbage": 1}


def test_a_new_stream_over_a_minute_older_than_the_receiver_is_replayed():
    verifier = Verifier(KEY, now=lambda: STAMP)
    old = Signer(KEY, now=lambda: STAMP - NEW_STREAM_WINDOW - 1).sign(attitude_packet(system_id=5))
    recent = Signer(KEY, now=lambda: STAMP - NEW_STREAM_WINDOW).sign(attitude_packet(system_id=6))
    assert verifier.check(old) == b"" and verifier.dropped["replayed"] == 1
    assert verifier.check(recent) == recent


def test_an_older_timestamp_on_a_known_stream_is_replayed():
    verifier = Verifier(KEY, now=lambda: STAMP)
    later = Signer(KEY, now=lambda: STAMP + 100).sign(attitude_packet())
    earlier = Signer(KEY, now=lambda: STAMP + 50).sign(attitude_packet())
    assert verifier.check(later) == later
    assert verifier.check(earlier) == b"" and verifier.dropped["replayed"] == 1
    # another link id is another stream (the specification's (system, component, link) key)
    other_link = Signer(KEY, now=lambda: STAMP + 50, link_id=1).sign(attitude_packet())
    assert verifier.check(other_link) == other_link


def test_a_forged_packet_far_in_the_future_does_not_lock_its_stream_out():
    # pymavlink's check_signature stores a stream's timestamp before the signature check;
    # ours stores only verified ones, so a forgery cannot make the real sender look old
    verifier = Verifier(KEY, now=lambda: STAMP)
    forged = Signer(OTHER_KEY, now=lambda: STAMP + 10**9).sign(attitude_packet())
    real = Signer(KEY, now=lambda: STAMP + 1).sign(attitude_packet())
    assert verifier.check(forged) == b"" and verifier.check(real) == real


# ---- the key file -----------------------------------------------------------------------


def test_the_key_is_sha256_of_the_passphrase_as_mavproxy_makes_it(tmp_path):
    path = tmp_path / "k"
    path.write_text("  correct-horse-battery-staple \n")
    assert read_key_file(path) == hashlib.sha256(b"correct-horse-battery-staple").digest()


@pytest.mark.parametrize(("content", "expected"), [
    (None, "no such signing key file"),
    ("", "one line"),
    ("first-passphrase\nsecond-passphrase\n", "2 lines"),
    ("short", "8 to 128"),
    ("has a space inside", "without spaces"),
    (b"\xff\xfe\x00binary", "binary"),
])
def test_a_bad_key_file_is_refused_naming_the_file(tmp_path, content, expected):
    path = tmp_path / "bad.key"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    with pytest.raises(KeyFileError, match=expected) as raised:
        read_key_file(path)
    assert str(path) in str(raised.value)


# ---- beyond loopback --------------------------------------------------------------------


def test_binding_or_sending_beyond_loopback_needs_a_key_or_insecure():
    assert check_exposure("127.0.0.1", [("localhost", 14550)], signed=False, insecure=False) is None
    assert "0.0.0.0" in check_exposure("0.0.0.0", [], signed=False, insecure=False)
    assert "192.168.1.9" in check_exposure("127.0.0.1", [("192.168.1.9", 14550)], signed=False, insecure=False)
    assert check_exposure("0.0.0.0", [], signed=True, insecure=False) is None
    assert check_exposure("0.0.0.0", [], signed=False, insecure=True) is None




def test_formation_sitl_refuses_a_bind_beyond_loopback_without_a_key(tmp_path, capsys):
    mission = short_mission(tmp_path, "paper_example", 1.0)
    assert main(["sitl", str(mission), "--bind", "0.0.0.0:0"]) == 2
    err = capsys.readouterr().err
    assert "refusing to run" in err and "0.0.0.0" in err and "--insecure" in err


def test_formation_sitl_names_a_bad_key_file(tmp_path, capsys):
    mission = short_mission(tmp_path, "paper_example", 1.0)
    mission.write_text(mission.read_text() + '\n[sitl]\nsigning_key_file = "missing.key"\n')
    with pytest.raises(SystemExit) as raised:
        main(["sitl", str(mission)])
    assert raised.value.code == 2
    err = capsys.readouterr().err
    assert "[sitl] signing_key_file" in err and str(tmp_path / "missing.key") in err


def test_an_empty_signing_key_file_in_the_mission_is_a_clear_error(tmp_path):
    mission = short_mission(tmp_path, "paper_example", 1.0)
    mission.write_text(mission.read_text() + '\n[sitl]\nsigning_key_file = ""\n')
    with pytest.raises(MissionError, match=r"sitl\.signing_key_file"):
        load_mission(mission)


# ---- a bridge with a key ----------------------------------------------------------------


class SignedClient(ScriptedClient):
    """A scripted client whose every packet is signed with ``key``; ``sent`` keeps them."""

    def __init__(self, port, script, key):
        super().__init__(port, script)
        self.signer = Signer(key)
        self.sent: list[bytes] = []

    def encode(self, message):
        packet = self.signer.sign(super().encode(message))
        self.sent.append(packet)
        return packet


@pytest.mark.sitl
def test_a_bridge_with_a_key_flies_only_signed_packets(tmp_path):
    # The client selects GUIDED and rolls right, signed. From 0.5 s an intruder without the
    # key sends SET_MODE RTL and a left roll, and replays the client's own signed SET_MODE
    # and targets: none of it is acted on, and each is counted by reason.
    vehicles = [Unicycle(f"u{i}", airspeed_mps=40.0, physics_dt_s=0.05, envelope=C172) for i in range(2)]
    bridge = Bridge(vehicles, BridgeConfig(duration_s=2.0, bind_port=0, lockstep_timeout_s=1.0, out_dir=tmp_path),
                    signing_key=KEY)
    intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    intruder_mav = encoder(66, 1)
    client: SignedClient

    def script(time_s, view):
        if time_s >= 0.5:
            for sid in (1, 2):
                for message in (set_mode(sid, RTL), roll_target(sid, -0.3)):
                    intruder.sendto(pack(intruder_mav, message), ("127.0.0.1", bridge.port))
            intruder.sendto(b"".join(client.sent[:4]), ("127.0.0.1", bridge.port))  # a replay
        selects = [set_mode(sid, GUIDED) for sid in (1, 2)] if time_s == 0.0 else []
        return selects + [roll_target(sid, 0.3) for sid in (1, 2)]

    client = SignedClient(bridge.port, script, KEY).start()
    try:
        result = bridge.run()
    finally:
        bridge.close()
    client.join()
    intruder.close()
    counters = result.counters
    assert counters.ignored["unsigned"] == 4 * 30  # 2 messages x 2 systems, ticks 10..39
    assert counters.ignored["replayed"] == 4 * 30
    assert counters.ignored["bad_signature"] == 0 and counters.mode_changes == 2  # the client's two
    assert counters.attitude_targets_flown == 2 * 40 and counters.lockstep_answers == 40
    truth = load_truth(tmp_path / "truth.npz")
    assert np.all(truth.mode[1:] == int(Mode.GUIDED))
    assert np.all(truth.flown_bank_rad[1:] == truth.flown_bank_rad[1, 0])
    # every telemetry packet was signed, and a ground station with the key verifies them all
    assert counters.packets_signed == counters.telemetry_sent
    receiver = pymavlink_receiver(KEY, timestamp=wall_stamp())
    for message in client.messages:
        [again] = receiver.parse_buffer(bytes(message.get_msgbuf()))
        assert again.get_type() == message.get_type()
    assert receiver.signing.goodsig_count == len(client.messages) > 0
    assert receiver.signing.badsig_count == 0


@pytest.mark.sitl
def test_a_bridge_with_a_key_ignores_an_unsigned_client_and_sends_it_nothing(tmp_path):
    vehicles = [Unicycle("u0", airspeed_mps=40.0, physics_dt_s=0.05, envelope=C172)]
    config = BridgeConfig(duration_s=0.5, bind_port=0, lockstep_timeout_s=0.05, startup_timeout_s=0.2,
                          out_dir=tmp_path)
    bridge = Bridge(vehicles, config, signing_key=KEY)

    def script(time_s, view):
        return [set_mode(1, GUIDED), roll_target(1, 0.3)]

    client = ScriptedClient(bridge.port, script, idle_timeout_s=1.0).start()
    try:
        result = bridge.run()
    finally:
        bridge.close()
    client.join()
    assert client.messages == []  # a peer that never sent a verified packet is sent nothing
    assert result.counters.lockstep_answers == 0 and result.counters.mode_changes == 0
    assert result.counters.attitude_targets_flown == 0 and result.counters.ignored["unsigned"] > 0
    assert result.counters.packets_verified == 0


def test_the_unsigned_path_is_byte_for_byte_the_framer_s():
    # without a key nothing is changed: the bridge sends the Framer's bytes as they are
    mav_a, mav_b = encoder(1), encoder(1)
    a = framer("ATTITUDE").frame(mav_a, 1, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0)
    b = pack(mav_b, mavlink.MAVLink_attitude_message(1, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0))
    assert a == b and not a[2] & 0x01


# ---- formation run ----------------------------------------------------------------------


@pytest.mark.sitl
def test_formation_run_signs_with_a_fresh_key_written_for_its_owner_only(tmp_path):
    mission = load_mission(quick_mission(tmp_path, 20.0))
    out = tmp_path / "run"
    result = run_mission(mission, out, rerun=False)
    assert result.report.ok and result.summary["checks"]
    key_file = out / KEY_NAME
    assert stat.S_IMODE(key_file.stat().st_mode) == 0o600
    read_key_file(key_file)  # a passphrase a ground station can be given
    counters = json.loads((out / "bridge.json").read_text())["counters"]
    assert counters["packets_signed"] == counters["telemetry_sent"] > 0
    assert counters["packets_verified"] > 0 and counters["attitude_targets_flown"] > 0
    assert all(counters["ignored"][r] == 0 for r in ("unsigned", "bad_signature", "replayed", "garbage"))
    guidance = json.loads((out / "guidance.json").read_text())
    assert guidance["signing_dropped"] == {"unsigned": 0, "bad_signature": 0, "replayed": 0, "garbage": 0}
    # a second run gets another key
    first = key_file.read_text()
    run_mission(mission, out, rerun=False)
    assert key_file.read_text() != first


@pytest.mark.sitl
def test_formation_run_uses_the_mission_s_key_file(tmp_path):
    path = quick_mission(tmp_path, 5.0)
    (tmp_path / "fleet.key").write_text("fleet-passphrase-for-the-test\n")
    path.write_text(path.read_text() + '\n[sitl]\nsigning_key_file = "fleet.key"\n')
    out = tmp_path / "run"
    run_mission(load_mission(path), out, rerun=False)
    assert not (out / KEY_NAME).exists()
    counters = json.loads((out / "bridge.json").read_text())["counters"]
    assert counters["packets_verified"] > 0 and counters["ignored"]["unsigned"] == 0
