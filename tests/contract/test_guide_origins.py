"""The guidance never assumes that EKF origins agree (guidance/guide/autopilot.py,
telemetry.py, client.py), against the fake ArduPlane: it asks each autopilot for its
GPS_GLOBAL_ORIGIN, refuses one that never says it, places every LOCAL_POSITION_NED in
the mission's frame, and takes an origin reset."""

import dataclasses
import json

import pytest
from arduplane_fake import FakeArduPlane, apm, fly, short_paper_mission

from contract import EkfOrigin, LocalFrame
from guidance.guide import HandshakeError, Timing

#: Each aircraft's origin, km from the mission's home in different directions.
ORIGINS_NE_M = ((-3000.0, 2000.0), (4000.0, 5000.0), (-6000.0, -1500.0))
#: A placed position's error: half a float32 ulp below 8192 m (2**-11 m) through the map's
#: Jacobian (within 0.2 % of 1), plus to_geodetic's 1e-6 m stop in the fake's inverse.
PLACED_TOLERANCE_M = 0.5 * 2.0**-10 * 1.002 + 2e-6


def far_origins_mission(duration_s: float = 3.0):
    mission = short_paper_mission(duration_s)
    vehicles = tuple(dataclasses.replace(v, origin_ne_m=ne) for v, ne in zip(mission.vehicles, ORIGINS_NE_M,
                                                                               strict=True))
    return dataclasses.replace(mission, vehicles=vehicles)


def assert_placed_where_the_fake_flies(client, fake, mission):
    for spec in mission.vehicles:
        local = client._aircraft[spec.name].telemetry.local
        flown = fake.aircraft[mission.system_id(spec.name)]
        assert (local.x, local.y) == pytest.approx((flown.north_m, flown.east_m), abs=PLACED_TOLERANCE_M)
        assert -local.z == pytest.approx(flown.altitude_m, abs=PLACED_TOLERANCE_M)


def test_an_aircraft_that_never_gives_its_origin_is_not_flown(tmp_path):
    mission = short_paper_mission(20.0)
    fake = FakeArduPlane(mission, origin=False)
    with pytest.raises(HandshakeError, match=r"v0 \(system 1\): no GPS_GLOBAL_ORIGIN \(its EKF origin, without which "
                                             r"its LOCAL_POSITION_NED cannot be placed\) within 2 s"):
        fly(mission, fake, tmp_path, timing=Timing(step_timeout_s=2.0))
    requests = [m for _, m in fake.sent("COMMAND_LONG", 1)
                if m.command == apm.MAV_CMD_REQUEST_MESSAGE and int(m.param1) == apm.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN]
    assert len(requests) >= 2  # asked again at each retry, as the other handshake steps are
    assert all(m.command != apm.MAV_CMD_DO_SET_MODE for _, m in fake.sent("COMMAND_LONG"))
    assert json.loads((tmp_path / "guidance.json").read_text())["error"].startswith("v0 (system 1)")


def test_positions_about_origins_km_apart_are_placed_in_the_mission_frame(tmp_path):
    mission = far_origins_mission()
    fake = FakeArduPlane(mission)
    client = fly(mission, fake, tmp_path)
    assert client.result.error is None
    assert_placed_where_the_fake_flies(client, fake, mission)
    # what the fake sent is about its own origin, kilometres off the mission frame
    assert all(abs(fake.origins[s].lat_e7 - fake.origins[1].lat_e7) > 10_000 for s in (2, 3))
    aircraft = json.loads((tmp_path / "guidance.json").read_text())["aircraft"]
    assert aircraft["v0"]["origin"] == dataclasses.asdict(mission.ekf_origin("v0"))


def test_an_origin_reset_is_taken_and_counted_and_a_malformed_one_dropped(tmp_path):
    mission = far_origins_mission(4.0)
    fake = FakeArduPlane(mission)
    lat, lon, _ = LocalFrame(*mission.home).to_geodetic(1500.0, -2500.0, 0.0)
    reset = EkfOrigin.at(lat * 57.29577951308232, lon * 57.29577951308232, mission.home[2])

    def origin_reset(f):
        f.origins[2] = reset
        f.send(f.encoders[2].gps_global_origin_encode(reset.lat_e7, reset.lon_e7, reset.alt_mm, 0).pack(f.encoders[2]))

    def malformed(f):
        f.send(f.encoders[3].gps_global_origin_encode(950_000_000, 0, 0, 0).pack(f.encoders[3]))

    fake.events[40] = origin_reset
    fake.events[50] = malformed
    client = fly(mission, fake, tmp_path)
    assert client.result.error is None
    assert client.result.origin_changes == 1
    aircraft = json.loads((tmp_path / "guidance.json").read_text())["aircraft"]
    assert (aircraft["v1"]["origin_changes"], aircraft["v2"]["bad_origins"]) == (1, 1)
    assert aircraft["v2"]["origin"] == dataclasses.asdict(mission.ekf_origin("v2"))  # the malformed one dropped
    assert_placed_where_the_fake_flies(client, fake, mission)
