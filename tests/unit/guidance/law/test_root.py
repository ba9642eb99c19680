"""The flown root's heading hold: Theorem 1's heading feedback about the profile's own
heading, so a root whose bank command turns it a little off still turns at omega0."""

import math
import random

import pytest

from guidance.law import LeaderProfile, RootHeadingHold, Saturation, SaturationKind, Segment, TrackerGains, wrap_angle

GAINS = TrackerGains(5.0, 0.15, heading_saturation=Saturation(SaturationKind.TANH, 1.0))


def fly(profile, hold, turn_ratio, duration_s=300.0, dt_s=0.05, heading_rad=0.3):
    """A root whose turns come out ``turn_ratio`` times what it is told (its bank model's
    error); returns (time, heading, flown turn rate) of the last command."""
    heading = heading_rad
    for k in range(int(round(duration_s / dt_s)) + 1):
        t = k * dt_s
        seen = heading
        flown = turn_ratio * hold.turn_rate_rps(t, heading)
        heading = wrap_angle(heading + flown * dt_s)
    return t, seen, flown


def test_a_root_turning_one_percent_slow_ends_up_turning_at_omega0():
    w0 = 0.08
    profile = LeaderProfile.constant(45.0, w0)
    hold = RootHeadingHold(profile, GAINS)
    _, heading, flown = fly(profile, hold, 0.99)
    assert flown == pytest.approx(w0, rel=1e-9)
    # the steady heading lag: k2 tanh(2 sin e) = w0 (1 / 0.99 - 1) makes up the shortfall
    lag = math.asin(math.atanh(w0 * (1 / 0.99 - 1) / GAINS.k2_rps) / 2)
    assert wrap_angle(hold.reference_rad - heading) == pytest.approx(lag, rel=1e-6)


def test_a_root_that_flies_its_commands_exactly_flies_the_profile_unchanged():
    profile = LeaderProfile((Segment(40.0, 45.0, 0.05), Segment(60.0, 50.0, -0.06, ramp_s=30.0),
                             Segment(100.0, 50.0, -0.06)))
    hold = RootHeadingHold(profile, GAINS)
    heading, previous = 3.0, profile.sample(0.0).turn_rate_rps  # crosses +-pi within seconds
    for k in range(4000):
        t = 0.05 * k
        if k:  # the exact heading of the profile, integrated as the trapezoids do (linear ramps)
            heading = wrap_angle(heading + 0.5 * (previous + profile.sample(t).turn_rate_rps) * 0.05)
        previous = profile.sample(t).turn_rate_rps
        assert hold.turn_rate_rps(t, heading) == pytest.approx(previous, abs=1e-9)


def test_the_reference_starts_at_the_roots_heading_and_a_new_run_restarts_it():
    profile = LeaderProfile.constant(45.0, 0.05)
    hold = RootHeadingHold(profile, GAINS)
    assert hold.turn_rate_rps(12.0, -2.0) == 0.05  # first command: no error yet
    assert hold.reference_rad == -2.0
    # a second on, the reference has turned 0.05 rad right of the heading: turn right harder
    assert hold.turn_rate_rps(13.0, -2.0) == pytest.approx(0.05 + GAINS.k2_rps * math.tanh(2 * math.sin(0.05)))
    assert hold.turn_rate_rps(1.0, 1.0) == 0.05 and hold.reference_rad == 1.0  # time went back


def fly_lossy(profile, hold, loss, seed, duration_s=120.0, dt_s=0.1, pass_age=True):
    """A root that flies its commands exactly (the unicycle), seen through a downlink that
    loses each tick's heading with probability ``loss`` (seeded): the hold gets the newest
    heading that arrived and its age. Returns the largest |omega - omega0| and how many ticks
    flew on an old heading."""
    rng = random.Random(seed)
    heading, seen, seen_s = 0.4, 0.4, 0.0
    worst, stale = 0.0, 0
    for k in range(int(round(duration_s / dt_s)) + 1):
        t = k * dt_s
        if k == 0 or rng.random() >= loss:
            seen, seen_s = heading, t
        stale += seen_s < t
        age = t - seen_s if pass_age else 0.0
        flown = hold.turn_rate_rps(t, seen, age)
        worst = max(worst, abs(flown - profile.sample(t).turn_rate_rps))
        heading = wrap_angle(heading + flown * dt_s)
    return worst, stale


def test_lost_telemetry_leaves_a_root_that_flies_its_commands_on_its_profile():
    # 20 % of the heading samples lost: each one compared with the reference of its own
    # instant reads no error, so the root flies omega0 to rounding; compared with the
    # current reference it would read omega0 * age behind and kick the turn by about
    # k2 tanh(2 omega0 age) = 2.4e-3 rad/s per lost sample (docs/paper.md §10)
    w0 = math.radians(4.5)
    profile = LeaderProfile.constant(45.0, w0)
    worst, stale = fly_lossy(profile, RootHeadingHold(profile, GAINS), 0.2, seed=3)
    assert stale > 100  # the pattern does lose samples
    assert worst < 1e-12
    kick = GAINS.k2_rps * math.tanh(2 * math.sin(w0 * 0.1))
    worst_ignoring_age, _ = fly_lossy(profile, RootHeadingHold(profile, GAINS), 0.2, seed=3, pass_age=False)
    assert worst_ignoring_age > 0.5 * kick  # what the age is there to prevent


def test_an_old_heading_meets_the_reference_of_its_own_instant_through_a_ramp():
    # within a linear ramp of the turn rate the trapezoid back over the age is exact
    profile = LeaderProfile((Segment(10.0, 45.0, 0.02), Segment(60.0, 45.0, 0.08, ramp_s=40.0)))

    def turned(a_s, b_s):  # the ramp's omega(t) = 0.02 + 0.06 (t - 10) / 40 integrated
        return 0.02 * (b_s - a_s) + 0.06 / 80.0 * ((b_s - 10.0) ** 2 - (a_s - 10.0) ** 2)

    hold = RootHeadingHold(profile, GAINS)
    # the first heading, 0.5 s old, is the reference of its instant: no error yet
    assert hold.turn_rate_rps(20.0, 1.0, age_s=0.5) == profile.sample(20.0).turn_rate_rps
    assert hold.reference_rad == pytest.approx(1.0 + turned(19.5, 20.0), abs=1e-15)
    # 0.3 s later a heading 0.4 s old, on the reference of its instant (19.9 s), reads no error
    got = hold.turn_rate_rps(20.3, 1.0 + turned(19.5, 19.9), age_s=0.4)
    assert got == pytest.approx(profile.sample(20.3).turn_rate_rps, abs=1e-14)
    # the same heading taken as new reads 0.4 s of the profile's turn behind: turn harder right
    late = RootHeadingHold(profile, GAINS)
    late.turn_rate_rps(20.0, 1.0, age_s=0.5)
    assert late.turn_rate_rps(20.3, 1.0 + turned(19.5, 19.9)) > got + 0.5 * GAINS.k2_rps * 2 * 0.02 * 0.4


@pytest.mark.parametrize("age_s", [-0.1, math.nan, math.inf])
def test_a_heading_from_the_future_or_of_no_age_is_refused(age_s):
    profile = LeaderProfile.constant(45.0, 0.05)
    with pytest.raises(ValueError, match="age"):
        RootHeadingHold(profile, GAINS).turn_rate_rps(1.0, 0.0, age_s)
