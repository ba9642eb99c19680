"""The .tlog files: the standard format (8-byte big-endian microseconds + packet), read
back by pymavlink's mavutil and by its mavlogdump.py tool."""

import json
import struct
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
from pymavlink import mavutil
from scripted import GUIDED, fly_scripted, roll_target, set_mode

from aircraft import Unicycle
from contract import envelope_for
from contract.wire import LOCKSTEP_COMPONENT_ID, encoder, mavlink, pack
from sitl.bridge import BridgeConfig
from sitl.records import TlogWriter, tlog_timestamp_us

START_UNIX_S = 1_767_225_600.0
MAVLOGDUMP = Path(sys.executable).with_name("mavlogdump.py")


def test_record_layout(tmp_path):
    packet = pack(encoder(1), mavlink.MAVLink_timesync_message(0, 5))
    writer = TlogWriter(tmp_path / "x.tlog")
    writer.write_many(1_000_000_000_000_123, [packet, packet])
    writer.write(7, packet)
    assert writer.packets == 3
    writer.close()
    data = (tmp_path / "x.tlog").read_bytes()
    record = 8 + len(packet)
    assert len(data) == 3 * record
    assert struct.unpack(">Q", data[:8])[0] == 1_000_000_000_000_123
    assert data[8:record] == packet
    assert data[record:2 * record] == data[:record]
    assert struct.unpack(">Q", data[2 * record:2 * record + 8])[0] == 7
    with pytest.raises(ValueError, match="is closed"):
        writer.write(8, packet)


def test_timestamps_are_start_plus_simulation_time():
    assert tlog_timestamp_us(START_UNIX_S, 0.0) == 1_767_225_600_000_000
    assert tlog_timestamp_us(START_UNIX_S, 0.05) == 1_767_225_600_050_000
    assert tlog_timestamp_us(START_UNIX_S, 299.95) == 1_767_225_899_950_000


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("tlog")
    envelope = envelope_for("c172p")
    vehicles = [
        Unicycle("alpha", 0.0, 0.0, 0.0, 40.0, 300.0, envelope, 1 / 120),
        Unicycle("bravo", 0.0, 100.0, 0.0, 40.0, 300.0, envelope, 1 / 120),
    ]

    def script(time_s, view):
        # alpha: GUIDED at the first tick, then a roll each tick, and an ignored one (no angle
        # selected); bravo, left in LOITER: one each tick, ignored too
        first = [set_mode(1, GUIDED)] if view.tick == 1 else []
        return [*first, roll_target(1, 0.1), roll_target(1, 0.1, mask=0xC7), roll_target(2, 0.2)]

    config = BridgeConfig(duration_s=3.0, bind_port=0, out_dir=out_dir, startup_timeout_s=10.0, lockstep_timeout_s=10.0,
                          start_unix_s=START_UNIX_S)
    result, _ = fly_scripted(vehicles, config, script)
    return result, out_dir


# packets each system sends over 3 s at 20 Hz (61 bursts, 60 ticks), and those sent to it
SENT_TO_IT = ("SET_ATTITUDE_TARGET", "SET_MODE")


def expected_types(system_id):
    counts = {
        "HEARTBEAT": 4, "SYS_STATUS": 4, "SYSTEM_TIME": 4, "HOME_POSITION": 1,
        "GPS_GLOBAL_ORIGIN": 1,  # in the first burst, as ArduPilot sends it when home is set
        "GLOBAL_POSITION_INT": 16, "GPS_RAW_INT": 16, "POSITION_TARGET_GLOBAL_INT": 4, "WIND": 4,
        "LOCAL_POSITION_NED": 61, "ATTITUDE": 61, "VFR_HUD": 61, "NAV_CONTROLLER_OUTPUT": 61,
        "STATUSTEXT": 1,  # the mission end
        "SET_ATTITUDE_TARGET": 120 if system_id == 1 else 60,
    }
    if system_id == 1:
        counts["HEARTBEAT"] += 1  # sent at once on the change to GUIDED (SET_MODE has no COMMAND_ACK)
        counts["SET_MODE"] = 1
        counts["TIMESYNC"] = 60  # the lockstep ticks, system 1's
    return counts


def read_with_mavutil(path):
    log = mavutil.mavlink_connection(str(path))
    messages = []
    while (message := log.recv_match()) is not None:
        messages.append(message)
    return messages


@pytest.mark.sitl
@pytest.mark.parametrize(("name", "system_id"), [("alpha", 1), ("bravo", 2)])
def test_mavutil_replays_every_packet(run, name, system_id):
    _result, out_dir = run
    messages = read_with_mavutil(out_dir / f"{name}.tlog")
    assert all(m.get_type() != "BAD_DATA" for m in messages)
    assert Counter(m.get_type() for m in messages) == expected_types(system_id)
    for m in messages:
        if m.get_type() in SENT_TO_IT:
            assert m.target_system == system_id and m.get_srcSystem() == 255
        else:
            assert m.get_srcSystem() == system_id
    # sequence numbers of the autopilot's own packets count up without gaps; the lockstep
    # clock (component 25) counts its own
    for component in (1, LOCKSTEP_COMPONENT_ID):
        own = [m.get_seq() for m in messages if (m.get_srcSystem(), m.get_srcComponent()) == (system_id, component)]
        assert own == [k % 256 for k in range(len(own))]
    # stamps: start + simulation time, in order
    for m in messages:
        if m.get_type() in ("LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT"):
            assert m._timestamp == pytest.approx(START_UNIX_S + m.time_boot_ms / 1000, abs=1e-6)
    stamps = [m._timestamp for m in messages]
    assert stamps == sorted(stamps) and stamps[0] == START_UNIX_S and stamps[-1] == START_UNIX_S + 3.0


@pytest.mark.sitl
def test_tlog_holds_what_the_bridge_sent(run):
    result, _out_dir = run
    sent = sum(c for c in result.counters.telemetry_sent_by_type.values())
    recorded = sum(sum(n for kind, n in expected_types(s).items() if kind not in SENT_TO_IT) for s in (1, 2))
    assert sent == result.counters.telemetry_sent == recorded


@pytest.mark.sitl
def test_mavlogdump_reads_the_files(run):
    _, out_dir = run
    for name, system_id in (("alpha", 1), ("bravo", 2)):
        output = subprocess.run(
            [sys.executable, str(MAVLOGDUMP), "--format", "json", str(out_dir / f"{name}.tlog")],
            capture_output=True, text=True, timeout=60, check=True,
        ).stdout
        records = [json.loads(line) for line in output.splitlines() if line.startswith("{")]
        assert Counter(r["meta"]["type"] for r in records) == expected_types(system_id)
        syncs = [r for r in records if r["meta"]["type"] == "TIMESYNC"]
        for r in syncs:
            assert r["meta"]["timestamp"] == pytest.approx(START_UNIX_S + r["data"]["ts1"] * 1e-9, abs=1e-6)
