"""The guidance's wind: WIND, the estimate, none or WIND with the nose's gusts
(guidance.motion.wind.WindSource), the
air-relative track it gives as heading, and what guidance.npz records of it."""

import math

import numpy as np
import pytest

from aircraft import Unicycle
from contract.wire import mavlink
from guidance.command import guidance_client
from guidance.guide import (
    UNSEEN_SOURCE,
    AircraftTelemetry,
    GuideRecorder,
    WindObservation,
    WindUsed,
    plan_connections,
)
from guidance.law import wrap_angle
from guidance.motion import GUST_BIAS_TIME_CONSTANT_S, WindSource, air_track_rad
from sitl.inprocess import motion_of
from sitl.mission import load_mission

from helpers import REPO_ROOT, quick_mission

AIRSPEED_MPS = 40.0
TURN_RATE_RPS = 0.1
TRUE_WIND = (2.0, 8.0)
#: What WIND says: (3, 4) m/s toward north and east is 5 m/s from atan2(-4, -3)
MESSAGE_WIND = (3.0, 4.0)
SIDESLIP_RAD = math.radians(1.0)


def wind_message(wind_ne_mps):
    return mavlink.MAVLink_wind_message(
        math.degrees(math.atan2(-wind_ne_mps[1], -wind_ne_mps[0])), math.hypot(*wind_ne_mps), 0.0)


def feed(telemetry, t_ms, with_wind=True, wind=MESSAGE_WIND):
    """One sample of an aircraft turning at TURN_RATE_RPS through air moving at TRUE_WIND,
    its nose SIDESLIP_RAD off its air track; returns the true air track, rad."""
    chi = TURN_RATE_RPS * t_ms / 1000.0
    vn = AIRSPEED_MPS * math.cos(chi) + TRUE_WIND[0]
    ve = AIRSPEED_MPS * math.sin(chi) + TRUE_WIND[1]
    telemetry.on_message(mavlink.MAVLink_local_position_ned_message(t_ms, 10.0, 20.0, -300.0, vn, ve, 0.0),
                         mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
    telemetry.on_message(mavlink.MAVLink_attitude_message(t_ms, 0.3, 0.0, chi - SIDESLIP_RAD, 0.0, 0.0, 0.0),
                         mavlink.MAVLINK_MSG_ID_ATTITUDE)
    telemetry.on_message(mavlink.MAVLink_vfr_hud_message(AIRSPEED_MPS, math.hypot(vn, ve), 0, 50, 300.0, 0.0),
                         mavlink.MAVLINK_MSG_ID_VFR_HUD)
    if with_wind:
        telemetry.on_message(wind_message(wind), mavlink.MAVLINK_MSG_ID_WIND)
    return chi


def test_fresh_wind_message_gives_the_heading_and_the_air_tracks_rate():
    telemetry = AircraftTelemetry(source=WindSource.AUTO)
    for k in range(20):
        chi = feed(telemetry, 100 * k, wind=TRUE_WIND)
    motion = telemetry.motion()
    assert motion is not None and telemetry.observation is not None
    assert telemetry.observation.used is WindUsed.MESSAGE
    assert motion.wind_ne_mps == pytest.approx(TRUE_WIND)
    assert motion.heading_rad == pytest.approx(chi, abs=1e-12)  # the air track, not the yaw
    assert telemetry.observation.yaw_rad == pytest.approx(chi - SIDESLIP_RAD)
    # the air track turns at the commanded rate; the course over ground does not (in wind)
    assert motion.turn_rate_rps == pytest.approx(TURN_RATE_RPS, rel=1e-9)


def test_the_speed_is_through_the_air_mass_not_vfr_huds_airspeed():
    # turbulence shakes the airspeed an aircraft reads by metres per second from one
    # instant to the next; the unicycle's v is its ground velocity less the wind
    # (docs/paper.md §8): here the air track's 40 m/s while VFR_HUD reads 3 m/s more
    telemetry = AircraftTelemetry(source=WindSource.AUTO)
    for k in range(5):
        feed(telemetry, 100 * k, wind=TRUE_WIND)
        telemetry.on_message(mavlink.MAVLink_vfr_hud_message(AIRSPEED_MPS + 3.0, 0.0, 0, 50, 300.0, 0.0),
                             mavlink.MAVLINK_MSG_ID_VFR_HUD)
    motion = telemetry.motion()
    assert motion is not None
    assert motion.speed_mps == pytest.approx(AIRSPEED_MPS, rel=1e-6)  # float32 velocities on the wire
    assert telemetry.turn_sample()[2] == pytest.approx(AIRSPEED_MPS + 3.0)  # the bank model flies the airspeed


def test_without_wind_message_auto_uses_the_estimate_with_its_sideslip_bias():
    telemetry = AircraftTelemetry(source=WindSource.AUTO)
    for k in range(20):
        feed(telemetry, 100 * k, with_wind=False)
    motion = telemetry.motion()
    assert motion is not None and telemetry.observation is not None
    assert telemetry.observation.used is WindUsed.ESTIMATE
    # the nose is 1 degree off the track: the estimate is off by about V beta = 0.70 m/s
    error = math.hypot(motion.wind_ne_mps[0] - TRUE_WIND[0], motion.wind_ne_mps[1] - TRUE_WIND[1])
    assert error == pytest.approx(AIRSPEED_MPS * SIDESLIP_RAD, rel=0.01)


def test_a_stale_wind_message_falls_back_to_the_estimate():
    telemetry = AircraftTelemetry(source=WindSource.AUTO, wind_fresh_s=1.0)
    feed(telemetry, 0)
    assert telemetry.motion() is not None
    assert telemetry.observation.used is WindUsed.MESSAGE
    feed(telemetry, 1000, with_wind=False)  # 1.0 s after the WIND: still fresh
    assert telemetry.motion() is not None
    assert telemetry.observation.used is WindUsed.MESSAGE
    feed(telemetry, 1100, with_wind=False)
    telemetry.motion()
    assert telemetry.observation.used is WindUsed.ESTIMATE
    assert telemetry.observation.estimate_ne_mps is not None


@pytest.mark.parametrize(("source", "with_wind", "used"), [
    (WindSource.MESSAGE, True, WindUsed.MESSAGE),
    (WindSource.MESSAGE, False, WindUsed.NONE),  # no estimate in its place
    (WindSource.ESTIMATE, True, WindUsed.ESTIMATE),  # the message is ignored
    (WindSource.NONE, True, WindUsed.NONE),
])
def test_each_source_uses_what_it_says(source, with_wind, used):
    telemetry = AircraftTelemetry(source=source)
    for k in range(3):
        feed(telemetry, 100 * k, with_wind=with_wind)
    motion = telemetry.motion()
    assert motion is not None and telemetry.observation is not None
    assert telemetry.observation.used is used
    expected = {WindUsed.MESSAGE: MESSAGE_WIND, WindUsed.NONE: (0.0, 0.0),
                WindUsed.ESTIMATE: telemetry.observation.estimate_ne_mps}[used]
    assert motion.wind_ne_mps == pytest.approx(expected)
    local = telemetry.local
    assert motion.heading_rad == pytest.approx(air_track_rad((local.vx, local.vy), motion.wind_ne_mps))
    if used is WindUsed.NONE:  # calm: the course over ground
        assert motion.heading_rad == pytest.approx(math.atan2(local.vy, local.vx))


def test_a_bad_wind_message_is_no_wind():
    telemetry = AircraftTelemetry(source=WindSource.MESSAGE)
    feed(telemetry, 0, with_wind=False)
    assert telemetry.on_message(mavlink.MAVLink_wind_message(0.0, math.nan, 0.0), mavlink.MAVLINK_MSG_ID_WIND)
    telemetry.motion()
    assert telemetry.observation.used is WindUsed.NONE


def test_no_motion_before_attitude_and_airspeed():
    telemetry = AircraftTelemetry()
    telemetry.on_message(mavlink.MAVLink_local_position_ned_message(0, 0.0, 0.0, 0.0, 40.0, 0.0, 0.0),
                         mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
    assert telemetry.motion() is None and telemetry.observation is None


def test_the_recorder_writes_the_wind_and_track_columns(tmp_path):
    mission = load_mission(quick_mission(tmp_path, 1.0))
    recorder = GuideRecorder(mission)
    name = recorder.names[1]
    seen = WindObservation(WindUsed.ESTIMATE, (1.0, 2.0), (1.5, 2.5), 0.3, 0.29, 40.0)
    calm = WindObservation(WindUsed.NONE, (0.0, 0.0), None, -0.1, -0.12, 41.0)
    recorder.record(0.0, {}, {}, {}, None, {name: seen})
    recorder.record(1.0 / mission.rates.guidance_hz, {}, {}, {}, None, {name: calm})
    recorder.save(tmp_path / "guidance.npz")
    d = np.load(tmp_path / "guidance.npz")
    assert d["wind_source"].dtype == np.int8
    assert d["wind_source"][:2, 1].tolist() == [int(WindUsed.ESTIMATE), int(WindUsed.NONE)]
    assert (d["wind_source"][2:, 1] == UNSEEN_SOURCE).all() and (d["wind_source"][:, 0] == UNSEEN_SOURCE).all()
    assert (d["used_wind_north_mps"][0, 1], d["used_wind_east_mps"][0, 1]) == (1.0, 2.0)
    assert (d["estimated_wind_north_mps"][0, 1], d["estimated_wind_east_mps"][0, 1]) == (1.5, 2.5)
    assert np.isnan(d["estimated_wind_north_mps"][1, 1])  # no estimate yet
    assert d["measured_track_rad"][:2, 1].tolist() == [0.3, -0.1]
    assert d["measured_yaw_rad"][:2, 1].tolist() == [0.29, -0.12]
    assert np.isnan(d["measured_track_rad"][:, 0]).all()


def test_in_process_motion_is_the_air_track_and_the_wind_at_the_vehicle():
    vehicle = Unicycle("u", 0.0, 0.0, 0.5, 20.0)
    vehicle.set_wind(3.0, -4.0)
    state = vehicle.state
    motion = motion_of(state)
    assert motion.heading_rad == state.track_rad
    assert motion.wind_ne_mps == (3.0, -4.0)
    assert motion.heading_rad == pytest.approx(
        air_track_rad((state.velocity_north_mps, state.velocity_east_mps), (3.0, -4.0)))


def feed_lossy(telemetry, t_ms, lost, with_wind=False):
    """feed() through a link that lost the messages named in ``lost`` (a set of
    'local', 'attitude', 'vfr'); VFR_HUD and the rest of the burst as feed() sends them."""
    chi = TURN_RATE_RPS * t_ms / 1000.0
    vn = AIRSPEED_MPS * math.cos(chi) + TRUE_WIND[0]
    ve = AIRSPEED_MPS * math.sin(chi) + TRUE_WIND[1]
    if "local" not in lost:
        telemetry.on_message(mavlink.MAVLink_local_position_ned_message(t_ms, 10.0, 20.0, -300.0, vn, ve, 0.0),
                             mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
    if "attitude" not in lost:
        telemetry.on_message(mavlink.MAVLink_attitude_message(t_ms, 0.3, 0.0, chi, 0.0, 0.0, 0.0),
                             mavlink.MAVLINK_MSG_ID_ATTITUDE)
    if "vfr" not in lost:
        telemetry.on_message(mavlink.MAVLink_vfr_hud_message(AIRSPEED_MPS, math.hypot(vn, ve), 0, 50, 300.0, 0.0),
                             mavlink.MAVLINK_MSG_ID_VFR_HUD)
    if with_wind:
        telemetry.on_message(wind_message(TRUE_WIND), mavlink.MAVLINK_MSG_ID_WIND)
    telemetry.motion()


def test_a_sample_whose_attitude_was_lost_does_not_feed_the_wind_estimate():
    # no sideslip here, so every sample of its own instant gives the true wind; a
    # LOCAL_POSITION_NED paired with the ATTITUDE before it (its own lost) would give a nose
    # omega 0.1 s = 0.01 rad behind, a sample 0.4 m/s off (the c172p's case: 0.35 m/s)
    rng = np.random.default_rng(5)
    telemetry = AircraftTelemetry(source=WindSource.ESTIMATE)
    unpaired = 0
    for k in range(300):
        lost = {name for name in ("attitude", "vfr") if rng.random() < 0.4}
        feed_lossy(telemetry, 100 * k, lost)
        unpaired += bool(lost) and not telemetry.paired()
    assert unpaired > 100
    error = math.hypot(telemetry.estimator.wind_ne_mps[0] - TRUE_WIND[0],
                       telemetry.estimator.wind_ne_mps[1] - TRUE_WIND[1])
    assert error < 1e-5  # float32 velocities on the wire


def test_a_companion_of_another_instant_gives_no_turn_sample():
    telemetry = AircraftTelemetry()
    feed_lossy(telemetry, 0, set())
    assert telemetry.turn_sample() is not None
    feed_lossy(telemetry, 100, {"attitude"})  # the roll held is 100 ms older than the track rate
    assert not telemetry.paired() and telemetry.turn_sample() is None
    feed_lossy(telemetry, 200, {"attitude", "vfr"})
    assert telemetry.turn_sample() is None
    feed_lossy(telemetry, 300, set())
    assert telemetry.paired() and telemetry.turn_sample()[0] == 0.3


def test_a_stale_wind_message_gives_way_to_the_estimate_less_its_bias_turned_with_the_track():
    # the nose SIDESLIP_RAD off the track: each estimator sample is V beta (0.70 m/s) off,
    # across the track, and turns with it; WIND says the truth. Once WIND goes stale (one
    # comes every fifth second) the wind flown is the estimate with the offset the last WIND
    # had from it, turned through the track's turn since, so the air track does not step
    telemetry = AircraftTelemetry(source=WindSource.AUTO, wind_fresh_s=1.0)
    worst_m, raw_m, stale = 0.0, [], 0
    for k in range(600):
        feed(telemetry, 100 * k, with_wind=k % 50 == 0, wind=TRUE_WIND)
        telemetry.motion()
        seen = telemetry.observation
        if k >= 300 and seen.used is WindUsed.ESTIMATE:  # past the filter's start, e^(-30 / 2.4)
            stale += 1
            worst_m = max(worst_m, math.dist(seen.wind_ne_mps, TRUE_WIND))
            raw_m.append(math.dist(seen.estimate_ne_mps, TRUE_WIND))
    assert stale > 200
    # the first-order filter (tau 2.4 s) passes a bias turning at omega scaled by
    # 1 / sqrt(1 + (omega tau)^2): 0.68 m/s, steady in the track's axes
    tau = telemetry.estimator.time_constant_s
    expected = AIRSPEED_MPS * math.sin(SIDESLIP_RAD) / math.hypot(1.0, TURN_RATE_RPS * tau)
    assert min(raw_m) == pytest.approx(expected, rel=1e-3) and max(raw_m) == pytest.approx(expected, rel=1e-3)
    assert worst_m < 1e-5  # float32 velocities, and the start's e^(-30 / 2.4) of 0.7 m/s


def feed_gust(telemetry, t_ms, true_wind, message_wind, lost=()):
    """feed() in ``true_wind`` (m/s) while WIND says ``message_wind``; ``lost`` names the
    messages the link lost ('attitude')."""
    chi = TURN_RATE_RPS * t_ms / 1000.0
    vn = AIRSPEED_MPS * math.cos(chi) + true_wind[0]
    ve = AIRSPEED_MPS * math.sin(chi) + true_wind[1]
    telemetry.on_message(mavlink.MAVLink_local_position_ned_message(t_ms, 10.0, 20.0, -300.0, vn, ve, 0.0),
                         mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
    if "attitude" not in lost:
        telemetry.on_message(mavlink.MAVLink_attitude_message(t_ms, 0.3, 0.0, chi - SIDESLIP_RAD, 0.0, 0.0, 0.0),
                             mavlink.MAVLINK_MSG_ID_ATTITUDE)
    telemetry.on_message(mavlink.MAVLink_vfr_hud_message(AIRSPEED_MPS, math.hypot(vn, ve), 0, 50, 300.0, 0.0),
                         mavlink.MAVLINK_MSG_ID_VFR_HUD)
    telemetry.on_message(wind_message(message_wind), mavlink.MAVLINK_MSG_ID_WIND)
    return chi


def test_gusts_fly_the_gust_wind_has_not_caught_up_with():
    # 30 s of a turn in TRUE_WIND that WIND reports; then a 3 m/s gust from the south that
    # WIND does not hold yet. auto flies WIND's wind, and its air track is the gust over v
    # off; gusts flies the gust at once, less the share the bias filter takes of it in one
    # sample (one minus e to the -0.1 s over its 10 s)
    gust = (TRUE_WIND[0] + 3.0, TRUE_WIND[1])
    results = {}
    for source in (WindSource.AUTO, WindSource.GUSTS):
        telemetry = AircraftTelemetry(source=source)
        for k in range(300):
            feed_gust(telemetry, 100 * k, TRUE_WIND, TRUE_WIND)
        telemetry.motion()
        assert telemetry.observation.wind_ne_mps == pytest.approx(TRUE_WIND, abs=1e-4)  # the bias is the sideslip's
        chi = feed_gust(telemetry, 30_000, gust, TRUE_WIND)
        motion = telemetry.motion()
        results[source] = (telemetry.observation, motion, chi)
    auto, auto_motion, chi = results[WindSource.AUTO]
    gusty, gusty_motion, _ = results[WindSource.GUSTS]
    assert auto.used is WindUsed.MESSAGE and gusty.used is WindUsed.GUSTS
    kept = math.exp(-0.1 / GUST_BIAS_TIME_CONSTANT_S)
    assert gusty.wind_ne_mps == pytest.approx((TRUE_WIND[0] + 3.0 * kept, TRUE_WIND[1]), abs=1e-4)
    assert auto.wind_ne_mps == pytest.approx(TRUE_WIND, abs=1e-5)
    auto_error = abs(wrap_angle(auto_motion.heading_rad - chi))
    gusty_error = abs(wrap_angle(gusty_motion.heading_rad - chi))
    # the gust seen as air velocity: 3 m/s north added to V along chi
    expected = abs(math.atan2(3.0 * math.sin(chi), AIRSPEED_MPS + 3.0 * math.cos(chi)))
    assert auto_error == pytest.approx(expected, rel=1e-4)
    assert gusty_error < 0.02 * auto_error
    assert gusty_motion.wind_ne_mps == gusty.wind_ne_mps  # the drift the law is given


def test_gusts_keep_the_last_gust_when_the_attitude_is_lost():
    # a lost ATTITUDE leaves no nose sample of this instant: the last gust stays on WIND's
    # wind, so the air track does not step back by the gust over v and forward again
    gust = (TRUE_WIND[0] + 3.0, TRUE_WIND[1])
    telemetry = AircraftTelemetry(source=WindSource.GUSTS)
    for k in range(300):
        feed_gust(telemetry, 100 * k, TRUE_WIND, TRUE_WIND)
    feed_gust(telemetry, 30_000, gust, TRUE_WIND)
    telemetry.motion()
    before = telemetry.observation.wind_ne_mps
    feed_gust(telemetry, 30_100, gust, TRUE_WIND, lost={"attitude"})
    telemetry.motion()
    assert not telemetry.paired()
    assert telemetry.observation.used is WindUsed.GUSTS
    assert telemetry.observation.wind_ne_mps == pytest.approx(before, abs=1e-9)


def test_gusts_without_a_fresh_wind_message_fly_as_auto():
    telemetry = AircraftTelemetry(source=WindSource.GUSTS, wind_fresh_s=1.0)
    for k in range(20):
        feed(telemetry, 100 * k, with_wind=False)
    telemetry.motion()
    assert telemetry.observation.used is WindUsed.ESTIMATE
    assert telemetry.observation.wind_ne_mps == telemetry.observation.estimate_ne_mps


@pytest.mark.parametrize(("option", "expected"), [(None, WindSource.GUSTS), ("auto", WindSource.AUTO)])
def test_the_mission_says_where_the_wind_comes_from_and_the_option_overrides_it(option, expected):
    mission = load_mission(REPO_ROOT / "missions" / "circle_turbulence_c172p.toml")
    assert mission.wind_source is WindSource.GUSTS
    plan = plan_connections(["udpout:127.0.0.1:9"], [v.name for v in mission.vehicles])  # nothing is sent
    client = guidance_client(mission, plan, None, option)
    try:
        assert {a.telemetry.source for a in client._aircraft.values()} == {expected}
    finally:
        client.close()
