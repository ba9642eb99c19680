"""The formation controller's bookkeeping: parents' rate estimates (docs/paper.md §5)."""

import math

import pytest

from guidance.law import (
    FormationController,
    FormationSpec,
    FormationTree,
    LeaderProfile,
    Member,
    Offset,
    Saturation,
    SaturationKind,
    TrackerGains,
    measured_motion,
)

GUIDANCE_HZ = 10.0
TELEMETRY_HZ = 5.0  # a new sample every second tick
ACCELERATION_MPS2 = 0.4  # the parent's airspeed ramps at this rate


def controller() -> FormationController:
    tree = FormationTree((Member("lead"), Member("wing", "lead", Offset(-50.0, 40.0))))
    gains = TrackerGains(5.0, 0.5, Saturation(SaturationKind.RADIAL, 60.0))
    return FormationController(FormationSpec(tree, LeaderProfile.constant(45.0, 0.0), gains, rate_window_s=0.5))


def parent_estimates(stamped: bool) -> list[float]:
    """The lead's airspeed rate as the controller estimates it at every guidance tick, fed the
    newest telemetry sample (held between samples, as a client holds its last message)."""
    c = controller()
    estimates = []
    for k in range(40):
        tick_s = k / GUIDANCE_HZ
        sample_s = math.floor(tick_s * TELEMETRY_HZ + 1e-9) / TELEMETRY_HZ
        speed = 45.0 + ACCELERATION_MPS2 * sample_s
        motion = measured_motion(0.0, 0.0, 0.0, speed, 0.0, sample_time_s=sample_s if stamped else None)
        estimates.append(c.with_rates("lead", tick_s, motion).acceleration_mps2)
    return estimates


def test_rates_of_slow_telemetry_come_from_its_own_timestamps():
    # A least-squares line through samples of an exact ramp has the ramp's slope, once the
    # samples span half the window (from the third sample, 0.4 s, on).
    settled = parent_estimates(stamped=True)[4:]
    assert settled == pytest.approx([ACCELERATION_MPS2] * len(settled), rel=1e-9)


def test_stamping_samples_with_the_tick_time_gives_a_staircase():
    # The defect the timestamps fix: the same sample seen at two tick times looks like a
    # speed that stops and then jumps, so the estimate swings around the true slope (by
    # 8.6 % of it with these rates and window, as measured).
    unstamped = parent_estimates(stamped=False)[4:]
    assert max(abs(e - ACCELERATION_MPS2) for e in unstamped) > 0.05 * ACCELERATION_MPS2


def test_a_parent_flying_a_command_is_given_that_velocity_and_keeps_its_measured_pose():
    # docs/paper.md §9: the adjoint orbit's velocity (20) from what the parent flies toward
    c = controller()
    lead = measured_motion(0.3, 100.0, -20.0, 43.0, 0.02, sample_time_s=1.0)
    wing = measured_motion(0.1, 40.0, -60.0, 47.0, 0.05, sample_time_s=1.0)
    given = c.given_motions({"lead": lead, "wing": wing}, {"lead": (45.0, 0.03), "wing": (46.0, 0.01)})
    assert (given["lead"].speed_mps, given["lead"].turn_rate_rps) == (45.0, 0.03)
    assert given["lead"].pose == lead.pose and given["lead"].sample_time_s == 1.0
    assert given["wing"] == wing  # not a parent: nothing follows its velocity
    # a parent not flying a command of this guidance is taken as measured
    assert c.given_motions({"lead": lead}, {})["lead"] == lead
    # and the commands follow the velocity given: the wing's adjoint speed is eq. (14)'s from it
    command = c.commands(1.0, given)["wing"]
    assert command.target.speed_mps == pytest.approx(math.hypot(45.0 - 0.03 * 40.0, 0.03 * -50.0), rel=1e-12)


def test_a_parents_rate_estimates_restart_when_its_velocitys_source_changes():
    c = controller()
    for k in range(5):  # measured: 43 m/s steady
        measured = c.given_motions({"lead": measured_motion(0, 0, 0, 43.0, 0.0, 0.1 * k)}, {})["lead"]
        c.with_rates("lead", 0.1 * k, measured)
    switched = c.given_motions({"lead": measured_motion(0, 0, 0, 43.0, 0.0, 0.5)}, {"lead": (45.0, 0.0)})["lead"]
    # the 2 m/s step between the two series is not an acceleration of 20 m/s^2
    assert c.with_rates("lead", 0.5, switched).acceleration_mps2 == 0.0


def test_no_rate_is_taken_from_samples_spanning_less_than_half_the_window():
    # a parent rolling into its first turn: 0, 0.036, 0.123 rad/s at 0, 0.1, 0.2 s (a
    # skywalker under its autopilot's own loiter, measured) is an omega' of 0.6 rad/s^2 in a
    # difference quotient; over 0.2 s of a 0.5 s window it is not used
    c = controller()
    rates = [c.with_rates("lead", 0.1 * k, measured_motion(0, 0, 0, 15.0, w, 0.1 * k)).turn_acceleration_rps2
             for k, w in enumerate((0.0, 0.036, 0.123))]
    assert rates == [0.0, 0.0, 0.0]
    # from a span of half the window on, the least-squares slope of the samples (here
    # exactly linear from 0.2 s: 0.123 + 0.1 rad/s^2 t) is used
    for k in range(3, 6):
        rated = c.with_rates("lead", 0.1 * k, measured_motion(0, 0, 0, 15.0, 0.123 + 0.01 * (k - 2), 0.1 * k))
    times = [0.1 * k for k in range(6)]
    values = [0.0, 0.036, 0.123, 0.133, 0.143, 0.153]
    mean_t, mean_w = sum(times) / 6, sum(values) / 6
    slope = sum((t - mean_t) * (w - mean_w) for t, w in zip(times, values, strict=True)) / sum(
        (t - mean_t) ** 2 for t in times)
    assert rated.turn_acceleration_rps2 == pytest.approx(slope, rel=1e-9)
