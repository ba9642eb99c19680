"""Ground-station housekeeping over the wire: parameters, the empty mission, stream rates
(SET_MESSAGE_INTERVAL, REQUEST_DATA_STREAM), requested messages, time sync, addressing,
and fixed outputs that get telemetry without speaking first."""

import math
import socket
import threading
from collections import Counter

import pytest
from pymavlink import mavutil
from scripted import CLIENT_COMPONENT_ID, CLIENT_SYSTEM_ID, command_long, fly_scripted

from aircraft import Unicycle
from contract import UNBOUNDED_UNICYCLE, envelope_for
from contract.wire import encoder, mavlink
from sitl.bridge import Bridge, BridgeConfig

ATTITUDE_ID = mavlink.MAVLINK_MSG_ID_ATTITUDE
REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
ACCEPTED, FAILED, UNSUPPORTED = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_FAILED, mavlink.MAV_RESULT_UNSUPPORTED

REQUESTS = {
    0: [mavlink.MAVLink_param_request_list_message(0, 0)],
    1: [mavlink.MAVLink_param_request_read_message(1, 1, b"AIRSPEED_MAX", -1),
        mavlink.MAVLink_param_request_read_message(2, 1, b"", 0),
        mavlink.MAVLink_param_request_read_message(1, 1, b"NO_SUCH_PARAM", -1),
        mavlink.MAVLink_param_set_message(1, 1, b"AIRSPEED_MAX", 99.0, REAL32),  # beyond the envelope
        mavlink.MAVLink_param_set_message(1, 1, b"AIRSPEED_MAX", 60.0, REAL32),
        mavlink.MAVLink_param_set_message(1, 1, b"NO_SUCH_PARAM", 1.0, REAL32)],
    2: [mavlink.MAVLink_mission_request_list_message(2, 1, mavlink.MAV_MISSION_TYPE_FENCE)],
    3: [command_long(1, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION),
        command_long(2, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION),
        command_long(1, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_WIND)],
    # ATTITUDE of system 2 at 2 Hz from tick 4 on
    4: [command_long(2, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, ATTITUDE_ID, 500_000),
        command_long(2, mavlink.MAV_CMD_GET_MESSAGE_INTERVAL, ATTITUDE_ID),
        command_long(2, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_BATTERY_STATUS, 500_000)],
    5: [mavlink.MAVLink_timesync_message(0, 123456789),
        mavlink.MAVLink_rc_channels_override_message(1, 1, *([1500] * 8)),
        mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)],
    6: [command_long(7, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION),  # not ours
        mavlink.MAVLink_command_long_message(1, 42, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)],
    # system 1's extended status (SYS_STATUS, GPS_RAW_INT, NAV_CONTROLLER_OUTPUT, ...) at 1 Hz, then
    # its POSITION group (GLOBAL_POSITION_INT, LOCAL_POSITION_NED) stopped
    8: [mavlink.MAVLink_request_data_stream_message(1, 1, mavlink.MAV_DATA_STREAM_EXTENDED_STATUS, 1, 1)],
    20: [mavlink.MAVLink_request_data_stream_message(1, 1, mavlink.MAV_DATA_STREAM_POSITION, 10, 0)],
}


def requests(time_s, view):
    return REQUESTS.get(view.tick - 1, [])


@pytest.fixture(scope="module")
def ground_station():
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    listener.settimeout(0.0)
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    vehicles = [
        Unicycle("one", airspeed_mps=40.0, altitude_m=300.0, envelope=envelope_for("c172p"), physics_dt_s=1 / 120),
        Unicycle("two", airspeed_mps=1.0, envelope=UNBOUNDED_UNICYCLE, physics_dt_s=0.01),
    ]
    config = BridgeConfig(duration_s=2.0, bind_port=0, startup_timeout_s=10.0, lockstep_timeout_s=10.0,
                          failsafe_timeout_s=100.0, outputs=(listener.getsockname(),))
    result, client = fly_scripted(vehicles, config, requests)
    heard = []
    parser = encoder(254)
    while True:
        try:
            heard.extend(parser.parse_buffer(listener.recv(65535)) or [])
        except BlockingIOError:
            break
    listener.close()
    return result, client, heard


@pytest.mark.sitl
def test_parameter_list_from_every_system(ground_station):
    _, client, _ = ground_station
    one = list(client.of("PARAM_VALUE", 1))
    two = list(client.of("PARAM_VALUE", 2))
    listed_one = {m.param_id: m.param_value for m in one[: one[0].param_count]}
    assert listed_one["SYSID_THISMAV"] == 1.0
    assert listed_one["AIRSPEED_MIN"] == 30.0 and listed_one["AIRSPEED_MAX"] == 65.0
    assert listed_one["ROLL_LIMIT_DEG"] == pytest.approx(45.0)
    assert listed_one["GUIDED_TIMEOUT"] == 100.0
    assert [m.param_index for m in one[: one[0].param_count]] == list(range(one[0].param_count))
    listed_two = {m.param_id: m.param_value for m in two[: two[0].param_count]}
    assert listed_two["SYSID_THISMAV"] == 2.0 and listed_two["ROLL_LIMIT_DEG"] == 45.0


@pytest.mark.sitl
def test_parameter_read_and_set(ground_station):
    _, client, _ = ground_station
    one = client.of("PARAM_VALUE", 1)
    count = one[0].param_count
    # after the list: read by name; the refused set echoes the value kept, the stored one the
    # new value (all three with index -1, as ArduPilot answers); the unknown names got nothing
    assert [(m.param_id, m.param_value, m.param_index) for m in one[count:]] == [
        ("AIRSPEED_MAX", 65.0, 0xFFFF), ("AIRSPEED_MAX", 65.0, 0xFFFF), ("AIRSPEED_MAX", 60.0, 0xFFFF),
    ]
    assert "Param write denied (AIRSPEED_MAX)" in [m.text for m in client.of("STATUSTEXT", 1)]
    two = client.of("PARAM_VALUE", 2)
    assert two[two[0].param_count].param_index == 0 and two[two[0].param_count].param_id == "SYSID_THISMAV"


@pytest.mark.sitl
def test_mission_is_empty(ground_station):
    _, client, _ = ground_station
    [count] = client.of("MISSION_COUNT")
    assert count.get_srcSystem() == 2 and count.count == 0
    assert count.mission_type == mavlink.MAV_MISSION_TYPE_FENCE
    assert (count.target_system, count.target_component) == (CLIENT_SYSTEM_ID, CLIENT_COMPONENT_ID)


@pytest.mark.sitl
def test_commands_are_acknowledged(ground_station):
    _, client, _ = ground_station
    acks = [(m.get_srcSystem(), m.command, m.result) for m in client.of("COMMAND_ACK")]
    assert acks == [
        (1, mavlink.MAV_CMD_REQUEST_MESSAGE, ACCEPTED),
        (2, mavlink.MAV_CMD_REQUEST_MESSAGE, ACCEPTED),
        (1, mavlink.MAV_CMD_REQUEST_MESSAGE, ACCEPTED),
        (2, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, ACCEPTED),
        (2, mavlink.MAV_CMD_GET_MESSAGE_INTERVAL, ACCEPTED),
        (2, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAV_RESULT_DENIED),  # a message not streamed
    ]
    [version] = client.of("AUTOPILOT_VERSION")
    assert version.get_srcSystem() == 1
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    assert len(client.of("HOME_POSITION", 2)) == 1 + 1  # streamed at t = 0, and on request
    assert len(client.of("WIND", 1)) == 3 + 1  # at 1 Hz over 2 s, and on request
    [interval] = client.of("MESSAGE_INTERVAL")
    assert (interval.message_id, interval.interval_us) == (ATTITUDE_ID, 500_000)


@pytest.mark.sitl
def test_message_interval_changes_the_stream_rate(ground_station):
    _, client, _ = ground_station
    one = [m.time_boot_ms for m in client.of("ATTITUDE", 1)]
    two = [m.time_boot_ms for m in client.of("ATTITUDE", 2)]
    assert one == list(range(0, 2001, 50))
    # every tick until the request during tick 4, then every 10th tick (20 Hz / 2 Hz)
    assert two == [0, 50, 100, 150, 200, 500, 1000, 1500, 2000]


@pytest.mark.sitl
def test_request_data_stream_sets_arduplanes_stream_groups(ground_station):
    _, client, _ = ground_station
    nav_one = len(client.of("NAV_CONTROLLER_OUTPUT", 1))
    nav_two = len(client.of("NAV_CONTROLLER_OUTPUT", 2))
    assert nav_two == 41  # 20 Hz: untouched
    assert nav_one == 9 + 2  # ticks 0-8 at 20 Hz, then tick 20 and 40 at 1 Hz
    local_one = [m.time_boot_ms for m in client.of("LOCAL_POSITION_NED", 1)]
    assert local_one == list(range(0, 1001, 50))  # stopped during tick 20
    assert len(client.of("LOCAL_POSITION_NED", 2)) == 41
    assert len(client.of("ATTITUDE", 1)) == 41  # EXTRA1: another group


@pytest.mark.sitl
def test_time_sync_requests_are_answered_by_the_autopilot(ground_station):
    _, client, _ = ground_station
    answers = [m for m in client.of("TIMESYNC", 1) if m.ts1 == 123456789]
    assert len(answers) == 1 and answers[0].tc1 == round(0.25 * 1e9)  # the simulation time of tick 5
    assert answers[0].get_srcComponent() == mavlink.MAV_COMP_ID_AUTOPILOT1


@pytest.mark.sitl
def test_other_messages_are_counted(ground_station):
    result, _, _ = ground_station
    ignored = result.counters.ignored
    assert ignored["unsupported"] == 1  # RC_CHANNELS_OVERRIDE
    assert ignored["wrong_target"] == 2  # system 7, and component 42 of system 1
    assert result.counters.heartbeats_received == 2  # the client's hello, and the one at tick 5
    assert sum(ignored.values()) == 3


@pytest.mark.sitl
def test_outputs_get_telemetry_but_not_the_replies(ground_station):
    result, _client, heard = ground_station
    kinds = Counter(m.get_type() for m in heard)
    assert kinds["LOCAL_POSITION_NED"] == 21 + 41
    assert kinds["TIMESYNC"] == 40
    for reply in ("PARAM_VALUE", "COMMAND_ACK", "MISSION_COUNT", "AUTOPILOT_VERSION"):
        assert kinds[reply] == 0
    assert kinds["BAD_DATA"] == 0
    assert math.isfinite(result.wall_time_s)


@pytest.mark.sitl
def test_a_mavutil_ground_station_connects():
    """pymavlink's own link classes, as MAVProxy uses them: heartbeat, mode, parameters, position."""
    vehicles = [Unicycle("one", airspeed_mps=40.0, altitude_m=300.0, envelope=envelope_for("c172p"),
                         physics_dt_s=1 / 120)]
    bridge = Bridge(vehicles, BridgeConfig(duration_s=600.0, clock="realtime", bind_port=0))
    runner = threading.Thread(target=bridge.run)
    runner.start()
    link = mavutil.mavlink_connection(f"udpout:127.0.0.1:{bridge.port}", source_system=255, dialect="ardupilotmega")
    try:
        link.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        heartbeat = link.wait_heartbeat(timeout=5)
        assert heartbeat is not None and link.target_system == 1 and heartbeat.get_srcComponent() == 1
        assert link.mavlink20()
        assert link.flightmode == "LOITER"  # pymavlink's ArduPlane mode names
        link.set_mode("RTL")
        ack = link.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert ack is not None and ack.result == ACCEPTED
        link.param_fetch_all()
        params = {}
        while len(params) < 5:
            message = link.recv_match(type="PARAM_VALUE", blocking=True, timeout=5)
            assert message is not None
            params[message.param_id] = message.param_value
        assert link.recv_match(type="HEARTBEAT", blocking=True, timeout=5) is not None
        assert link.flightmode == "RTL"
        position = link.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=5)
        assert position is not None and position.relative_alt < 300_000  # descending to RTL_ALTITUDE
    finally:
        bridge.stop()
        runner.join(30)
        link.close()
    assert not runner.is_alive()
