"""Telemetry by its own time, its ages and the link's delay, stale parents, and the motions
predicted to when the commands act (guidance.guide.telemetry, guidance.guide.latency; docs/paper.md §10)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from aircraft import Unicycle, VehicleCommand
from contract.wire import mavlink
from guidance.guide import DELAY_BOUND_S, STALE_S, AircraftTelemetry, GuideResult, LatencyCompensation
from guidance.law import (
    FormationController,
    FormationSpec,
    FormationTree,
    LeaderProfile,
    Member,
    Motion,
    Offset,
    Saturation,
    SaturationKind,
    Segment,
    TrackerGains,
    follower_target,
)
from guidance.motion import WindSource, predict_motion
from sitl.inprocess import motion_of

V_MPS, W_RPS = 45.0, 0.0785


def datagram(telemetry, t_ms, north_m=None, wind=None):
    """One instant's LOCAL_POSITION_NED, ATTITUDE, VFR_HUD (and WIND) of an aircraft circling
    at V_MPS, W_RPS, in the order the autopilot sends them."""
    chi = W_RPS * t_ms / 1000.0
    north = 500.0 * math.sin(chi) if north_m is None else north_m
    vn, ve = V_MPS * math.cos(chi), V_MPS * math.sin(chi)
    telemetry.on_message(mavlink.MAVLink_local_position_ned_message(t_ms, north, 0.0, -300.0, vn, ve, 0.0),
                         mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
    telemetry.on_message(mavlink.MAVLink_attitude_message(t_ms, 0.3, 0.0, chi, 0.0, 0.0, 0.0),
                         mavlink.MAVLINK_MSG_ID_ATTITUDE)
    telemetry.on_message(mavlink.MAVLink_vfr_hud_message(V_MPS + t_ms / 1e4, V_MPS, 0, 50, 300.0, 0.0),
                         mavlink.MAVLINK_MSG_ID_VFR_HUD)
    if wind is not None:
        direction = math.degrees(math.atan2(-wind[1], -wind[0]))
        telemetry.on_message(mavlink.MAVLink_wind_message(direction, math.hypot(*wind), 0.0),
                             mavlink.MAVLINK_MSG_ID_WIND)


def test_a_reordered_datagram_never_moves_the_state_back_and_is_counted():
    telemetry, reference = AircraftTelemetry(source=WindSource.MESSAGE), AircraftTelemetry(source=WindSource.MESSAGE)
    for k in range(6):
        datagram(telemetry, 100 * k, wind=(1.0, 2.0))
        datagram(reference, 100 * k, wind=(1.0, 2.0))
    before = telemetry.motion()
    vfr = telemetry.vfr
    datagram(telemetry, 200, north_m=-999.0, wind=(9.0, 9.0))  # late: from before the newest
    after = telemetry.motion()
    assert after == before
    assert telemetry.vfr is vfr  # VFR_HUD is paired with the LOCAL_POSITION_NED before it: late too
    assert telemetry.reordered == 4 and telemetry.repeated == 0  # LOCAL, ATTITUDE, VFR_HUD, WIND
    datagram(telemetry, 600)
    datagram(reference, 600)
    moved = telemetry.motion()
    assert moved.sample_time_s == 0.6 and moved.wind_ne_mps == pytest.approx((1.0, 2.0))
    assert moved == reference.motion()  # the late datagram reached neither the track rate nor the wind


def test_a_duplicated_datagram_is_ignored():
    telemetry = AircraftTelemetry()
    for k in range(4):
        datagram(telemetry, 100 * k)
    before = telemetry.motion()
    datagram(telemetry, 300)
    assert telemetry.motion() == before
    assert telemetry.repeated == 2 and telemetry.reordered == 0  # VFR_HUD has no time to repeat


def test_the_counters_reach_the_guidance_result():
    telemetry = {"a": AircraftTelemetry(), "b": AircraftTelemetry()}
    for t in (0, 100, 100, 50):
        datagram(telemetry["a"], t)
    latency = LatencyCompensation()
    latency.observe("a", 0.35, 0.1, synchronized=True)
    result = GuideResult()
    latency.report(result, telemetry)
    assert (result.telemetry_reordered, result.telemetry_repeated, result.stale_motions) == (3, 2, 0)
    assert result.link_delay_s == {"a": pytest.approx(0.25)}


# --- ages and delays -----------------------------------------------------------------------


def test_the_delay_is_the_median_age_on_arrival_of_irregular_samples():
    rng = np.random.default_rng(7)
    latency = LatencyCompensation()
    sample_s, ages = 0.0, []
    for k in range(1, 200):
        tick = 0.1 * k
        # a sample arrives at this tick with probability 0.8, 0.2 s plus jitter old
        if rng.uniform() < 0.8:
            age = round(0.2 + float(rng.uniform(0.0, 0.1)), 3)
            sample_s = max(sample_s, tick - age)
            ages.append(round(tick - sample_s, 12))
        latency.observe("wing", tick, sample_s, synchronized=True)
    # the median of the last 21 arrivals, not of every tick's age (a lost sample is not a late one)
    assert latency.delay_s("wing") == pytest.approx(float(np.median(ages[-21:])), abs=1e-9)
    assert 0.2 <= latency.delay_s("wing") <= 0.3


def test_the_delay_estimate_is_bounded():
    latency = LatencyCompensation()
    for k in range(30):
        latency.observe("wing", 0.1 * k + 2.0, 0.1 * k, synchronized=True)
    assert latency.delay_s("wing") == DELAY_BOUND_S
    assert latency.lead_s() == DELAY_BOUND_S


def test_on_its_own_clock_the_offset_is_taken_out_and_the_jitter_remains():
    latency = LatencyCompensation()
    offset = 1234.567  # the autopilot booted long before the guidance started
    extra = [0.0, 0.05, 0.0, 0.08, 0.05, 0.0, 0.05]  # each sample newer than the last
    for k, e in enumerate(extra):
        latency.observe("wing", 0.1 * k, 0.1 * k + offset - 0.2 - e, synchronized=False)
    assert latency.delay_s("wing") == pytest.approx(0.05, abs=1e-9)  # 0.2 s is not seen, the jitter is
    assert latency.observe("wing", 0.7, 0.6 + offset - 0.2, synchronized=False) == pytest.approx(0.1, abs=1e-9)


def test_ages_below_time_boot_ms_resolution_are_none():
    latency = LatencyCompensation()
    assert latency.observe("wing", 1 / 30, 0.033, synchronized=True) == 0.0
    assert latency.observe("wing", 0.1, 0.1004, synchronized=True) == 0.0


# --- the motions the law is given ----------------------------------------------------------


def two_ship():
    tree = FormationTree((Member("lead"), Member("wing", "lead", Offset(-60.0, -60.0))))
    return FormationController(FormationSpec(tree, LeaderProfile.constant(V_MPS, W_RPS), TrackerGains(6.0, 0.15)))


def circling(t, radius_m=V_MPS / W_RPS, sample=True):
    chi = W_RPS * t
    return Motion(chi, radius_m * math.sin(chi), radius_m * (1 - math.cos(chi)), V_MPS, W_RPS,
                  sample_time_s=t if sample else None)


def test_with_no_delay_the_law_gets_exactly_what_it_got_before():
    plain, latent = two_ship(), two_ship()
    latency = LatencyCompensation()
    for k in range(30):
        t = 0.1 * k
        motions = {"lead": circling(t), "wing": replace(circling(t, 600.0), north_m=circling(t, 600.0).north_m - 50)}
        expected = plain.commands(t, motions)
        got = latent.commands(t, latency.motions_at_action(t, motions, latent, synchronized=True))
        assert got == expected


def assert_same_motion(got, expected):
    """Equal to rounding in the horizon (a sum of tick times)."""
    for name in ("heading_rad", "north_m", "east_m", "speed_mps", "turn_rate_rps", "acceleration_mps2",
                 "turn_acceleration_rps2", "sample_time_s"):
        assert getattr(got, name) == pytest.approx(getattr(expected, name), abs=1e-9), name


def test_every_motion_is_predicted_to_when_the_command_acts():
    controller, reference = two_ship(), two_ship()
    latency = LatencyCompensation()
    for k in range(25):  # the wing's samples 0.2 s late; the lead's 0.3 s, and its last two lost
        t = 0.1 * k
        lead_t, wing_t = max(0.0, min(t - 0.3, 1.8)), max(0.0, t - 0.2)
        motions = {"lead": circling(lead_t), "wing": circling(wing_t, 600.0)}
        used = latency.motions_at_action(t, motions, controller, synchronized=True)
        rated = reference.with_rates("lead", t, motions["lead"])
    lead = latency.lead_s()
    assert lead == pytest.approx(0.3)
    act_s = 2.4 + lead
    assert_same_motion(used["lead"], predict_motion(rated, act_s - 1.8))
    assert_same_motion(used["wing"], predict_motion(motions["wing"], act_s - 2.2))
    # both at one instant: the lead where it is at that time, exactly on its circle
    assert (used["lead"].north_m, used["lead"].east_m) == pytest.approx(
        (circling(act_s).north_m, circling(act_s).east_m), abs=1e-6)
    assert used["lead"].sample_time_s == pytest.approx(act_s) == used["wing"].sample_time_s


def test_a_virtual_root_is_predicted_by_the_lead_alone():
    controller, latency = two_ship(), LatencyCompensation()
    for k in range(10):
        latency.observe("wing", 0.1 * k, 0.1 * k - 0.2, synchronized=True)
    root = replace(circling(1.0, sample=False), acceleration_mps2=0.0, turn_acceleration_rps2=0.0)
    used = latency.motions_at_action(1.0, {"lead": root}, controller, synchronized=True)
    assert_same_motion(used["lead"], predict_motion(root, 0.2))


def test_a_stale_parent_is_not_flown_against():
    controller, latency = two_ship(), LatencyCompensation()
    t = 5.0
    motions = {"lead": circling(t - STALE_S - 0.1), "wing": circling(t, 600.0)}
    used = latency.motions_at_action(t, motions, controller, synchronized=True)
    assert "lead" not in used and "wing" in used
    assert "wing" not in controller.commands(t, used)  # no command against stale data
    assert latency.stale_motions == 1
    assert latency.ages == {"lead": pytest.approx(STALE_S + 0.1), "wing": 0.0}
    motions["lead"] = circling(t - STALE_S + 0.1)  # just young enough
    assert "wing" in controller.commands(t, latency.motions_at_action(t, motions, controller, synchronized=True))


# --- closed loop over a lossy, late link -----------------------------------------------------

OFFSETS = {"left": Offset(-60.0, -60.0), "right": Offset(-60.0, 60.0)}
PROFILE = LeaderProfile((Segment(70.0, V_MPS, W_RPS), Segment(70.0, V_MPS, -W_RPS, ramp_s=15.0)))


def fly(loss, latency_s, jitter_s, compensate, seed=4, duration_s=140.0, dt_s=0.1):
    """The default V (as unicycles, star graph under an S-turning leader: Prop. 4) flown over a
    link that loses ``loss`` of the datagrams each way and delivers the rest ``latency_s`` plus
    up to ``jitter_s`` late (so reordered), guidance at 10 Hz; returns each tick's largest
    follower distance to its true adjoint orbit, m."""
    rng = np.random.default_rng(seed)
    tree = FormationTree((Member("lead"), *(Member(n, "lead", o) for n, o in OFFSETS.items())))
    gains = TrackerGains(6.0, 0.15, Saturation(SaturationKind.RADIAL, 60.0))
    controller = FormationController(FormationSpec(tree, PROFILE, gains))
    latency = LatencyCompensation()
    vehicles = {"lead": Unicycle("lead", airspeed_mps=V_MPS),
                "left": Unicycle("left", -60.0, -60.0, airspeed_mps=V_MPS),
                "right": Unicycle("right", -60.0, 60.0, airspeed_mps=V_MPS)}
    down, up, seen, errors = [], [], {}, []

    def late():
        return latency_s + jitter_s * float(rng.uniform())

    for k in range(int(round(duration_s / dt_s))):
        t = k * dt_s
        truth = {n: replace(motion_of(v.state), sample_time_s=t) for n, v in vehicles.items()}
        down += [(t + late(), m) for m in truth.items() if rng.uniform() >= loss]
        for _, (name, motion) in [d for d in down if d[0] <= t + 1e-9]:
            if name not in seen or motion.sample_time_s > seen[name].sample_time_s:
                seen[name] = motion  # newest by its own time, as the telemetry keeps it
        down = [d for d in down if d[0] > t + 1e-9]
        used = latency.motions_at_action(t, seen, controller, synchronized=True) if compensate else seen
        for name, command in controller.commands(t, used).items():
            if name != "lead" and rng.uniform() >= loss:
                up.append((t + late(), t, name, command))
        for _, _, name, command in sorted(d for d in up if d[0] <= t + 1e-9):
            vehicles[name].command(VehicleCommand(command.airspeed_mps, command.turn_rate_rps, 0.0))
        up = [d for d in up if d[0] > t + 1e-9]
        s = PROFILE.sample(t)
        vehicles["lead"].command(VehicleCommand(s.speed_mps, s.turn_rate_rps, 0.0))
        errors.append(max(math.dist((truth[n].north_m, truth[n].east_m),
                                    (follower_target(truth["lead"], o)[0].north_m,
                                     follower_target(truth["lead"], o)[0].east_m)) for n, o in OFFSETS.items()))
        for v in vehicles.values():
            v.advance(dt_s)
    return np.array(errors)


def test_over_a_lossy_late_link_prediction_keeps_the_formation():
    settled = slice(400, None)  # from 40 s: every follower has joined its slot
    perfect = fly(0.0, 0.0, 0.0, compensate=True)
    plain = fly(0.2, 0.2, 0.05, compensate=False)
    predicted = fly(0.2, 0.2, 0.05, compensate=True)
    p, u, c = (float(np.sqrt(np.mean(e[settled] ** 2))) for e in (perfect, plain, predicted))
    print(f"rms error settled: perfect {p:.3f} m, 20 % / 200 ms plain {u:.3f} m, predicted {c:.3f} m")
    assert max(predicted[settled]) < 5.0  # the default mission's tolerance_m: no follower is lost
    assert c < 0.5 * u
    assert c < 2.0 * p  # the target of issue 12 at 20 % and 200 ms (docs/paper.md §10)
