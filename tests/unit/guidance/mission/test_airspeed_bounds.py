"""The formation law itself keeps every follower's commanded airspeed positive and inside
the range :func:`guidance.law.formation.airspeed_bounds` proves, on every shipped mission,
and the bridge flies every airspeed command as sent, with no clamp on either side.

The bridge clamps airspeed to the aircraft's envelope (a 30 m/s floor for the c172p), and
the guidance keeps what it sends inside the autopilot's AIRSPEED_MIN..AIRSPEED_MAX, so
truth airspeeds above stall alone cannot tell the law's guarantee from a clamp; these
tests read what the guidance computed and sent (guidance.npz) instead.

Ticks. Row k of guidance.npz is what guidance answered at tick k, from the telemetry of
truth row k: ``measured_*`` is the (v, omega) the law was given (VFR_HUD airspeed and the
track-rate estimate; a virtual root's profile), ``commanded_airspeed_mps`` the law's v,
``sent_airspeed_mps`` the airspeed target in force after tick k (where the autopilot's
target stands on its slew toward the last GUIDED_CHANGE_SPEED sent; NaN before the first).
While the law's airspeed moves, the guidance sends it as a slew (a goal one refresh ahead
and the acceleration to reach it, docs/mavlink.md), so the target in force is not the law's
value of the tick but follows it; a steady one is sent at once. The bridge records truth
row k before tick k's commands arrive, so the airspeed flown after tick k is truth row
k + 1's ``flown_*``.
"""

import math

import numpy as np
import pytest
from flights import MISSIONS, SHIPPED, Flight

from guidance.law import steady_velocities
from guidance.mission import UNICYCLE
from sitl.mission import load_mission

pytestmark = pytest.mark.sitl

#: A command's airspeed is a float32: rounding to nearest moves it by at most 2^-24 of
#: itself (3e-6 m/s at 50 m/s); any clamp moves it further.
FLOAT32_REL = 2.0**-24
#: Float64 rounding in recomputing (14) and the bounds, relative.
FLOAT64_REL = 1e-12


def _params() -> list:
    """Every shipped mission; those flying JSBSim aircraft marked jsbsim."""
    params = []
    for name in SHIPPED:
        mission = load_mission(MISSIONS / f"{name}.toml")
        jsbsim = any(v.aircraft != UNICYCLE for v in mission.vehicles)
        params.append(pytest.param(name, marks=[pytest.mark.jsbsim] if jsbsim else []))
    return params


ALL = _params()
#: Missions in turbulence: the parents' gust-driven departures from their steady velocity
#: put a follower's band off by more than the delta the bound allows for (which reads the
#: velocities given to the law), so the bound promised once formed is not theirs to show;
#: the law's own bound at every tick still is, and so is the unclamped airspeed.
TURBULENT = {"circle_turbulence_c172p"}
FORMED = [p for p in ALL if p.values[0] not in TURBULENT]


def guidance_columns(f: Flight, *keys: str) -> dict[str, np.ndarray]:
    """The ``keys`` columns of the flight's guidance.npz (per tick, per vehicle)."""
    with np.load(f.out / "guidance.npz", allow_pickle=False) as data:
        return {key: data[key] for key in keys}


def answered(f: Flight) -> np.ndarray:
    """Indices k of the ticks guidance answered whose flown command truth row k + 1 holds."""
    ticks = np.nonzero(f.guidance.seen)[0]
    return ticks[ticks + 1 < len(f.truth.time_s)]


def seen_motion(f: Flight, ticks: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(airspeed m/s, turn rate rad/s) of every member at ``ticks`` as guidance saw them:
    the measured (v, omega) it gave the law (guidance.npz ``measured_*``)."""
    cols = guidance_columns(f, "measured_airspeed_mps", "measured_turn_rate_rps")
    v, w = cols["measured_airspeed_mps"][ticks], cols["measured_turn_rate_rps"][ticks]
    return {name: (v[:, f.guidance.column(name)], w[:, f.guidance.column(name)]) for name in f.mission.tree.names}


def steady_motion(f: Flight, ticks: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(v m/s, omega rad/s) of every member at ``ticks`` with the whole formation on its
    adjoint orbits behind a root flying its profile exactly: what airspeed_bounds assumes."""
    formation = f.mission.formation
    rows = [steady_velocities(formation.tree, formation.profile.sample(float(t))) for t in f.guidance.time_s[ticks]]
    return {name: (np.array([r[name][0] for r in rows]), np.array([r[name][1] for r in rows]))
            for name in formation.tree.names}


def chain_converged_s(f: Flight, name: str) -> float:
    """When ``name`` and every follower between it and the root have converged for good, s
    (summary.json convergence_time_s: the distance to the adjoint orbit stays below the
    mission's tolerance from then on)."""
    tree, times = f.mission.tree, []
    while name != tree.root.name:
        times.append(f.vehicle(name)["convergence_time_s"])
        name = tree.member(name).parent
    assert None not in times, "the chain never converged"
    return max(times)


def through_the_air(f: Flight, ticks: np.ndarray, follower: str, parent: str, target_speed: np.ndarray) -> np.ndarray:
    """||v_tilde R_tilde e1 + d - w|| at ``ticks`` (docs/paper.md §8): the adjoint orbit's
    velocity through the follower's air, with R_tilde the target heading guidance
    recorded, d the parent's wind as guidance used it (none behind a ground-referenced
    virtual leader) and w the follower's own. In calm air it is v_tilde."""
    cols = guidance_columns(f, "target_heading_rad", "used_wind_north_mps", "used_wind_east_mps")
    heading = cols["target_heading_rad"][ticks, f.guidance.column(follower)]
    own_n = cols["used_wind_north_mps"][ticks, f.guidance.column(follower)]
    own_e = cols["used_wind_east_mps"][ticks, f.guidance.column(follower)]
    if parent == f.mission.tree.root.name and f.mission.virtual_root is not None:
        assert f.mission.ground_root, "an air-frame leader drifts with a wind guidance does not record"
        drift_n = drift_e = np.zeros(len(ticks))
    else:
        drift_n = cols["used_wind_north_mps"][ticks, f.guidance.column(parent)]
        drift_e = cols["used_wind_east_mps"][ticks, f.guidance.column(parent)]
    return np.hypot(target_speed * np.cos(heading) + drift_n - own_n, target_speed * np.sin(heading) + drift_e - own_e)


@pytest.mark.parametrize("name", ALL)
def test_commanded_airspeed_is_within_k1_of_the_adjoint_speed(flights, name):
    """Remark after Theorem 1, in a wind (docs/paper.md §8): u_i = -k1 sigma(e) +
    v_tilde R_tilde e1 + d, the air velocity flown u_i - w, so
    ||v_tilde R_tilde e1 + d - w|| - k1 sup||sigma|| <= v_i <= ... + k1 sup||sigma|| at every
    tick, with v_tilde = ||(v_j - omega_j y_bar, omega_j x_bar)|| (14) from the parent's
    (v_j, omega_j) as guidance measured them; and the command is positive."""
    f = flights(name)
    ticks = answered(f)
    assert len(ticks) == len(f.truth.time_s) - 1  # guidance answered every tick
    gains = f.mission.formation.gains
    margin_mps = gains.k1_mps * gains.position_saturation.norm_bound
    seen = seen_motion(f, ticks)
    for m in f.mission.tree.followers:
        column = f.guidance.column(m.name)
        commanded = f.guidance.commanded_airspeed_mps[ticks, column]
        target = f.guidance.target_speed_mps[ticks, column]
        v, w = seen[m.parent]
        assert np.isfinite(v).all() and np.isfinite(w).all(), m.parent
        expected = np.hypot(v - w * m.offset.right_m, w * m.offset.forward_m)
        np.testing.assert_allclose(target, expected, rtol=FLOAT64_REL, err_msg=m.name)
        air = through_the_air(f, ticks, m.name, m.parent, target)
        assert np.abs(commanded - air).max() <= margin_mps * (1 + FLOAT64_REL) + FLOAT64_REL * air.max(), m.name
        assert commanded.min() > 0.0, m.name


@pytest.mark.parametrize("name", FORMED)
def test_commanded_airspeed_stays_within_airspeed_bounds(flights, name):
    """airspeed_bounds: command_min <= v_i <= command_max, inside the envelope.

    It assumes the root flies its profile exactly and every follower above i flies its
    adjoint orbit. A follower sees its parent's measured (v_j, omega_j) instead, and since
    ||(v - omega y, omega x)|| changes by at most |dv| + ||p_bar_i|| |d omega|, at every
    tick v_i lies within delta_i = |v_j - v_j*| + ||p_bar_i|| |omega_j - omega_j*| of the
    range, (v_j*, omega_j*) being the parent's velocity under those assumptions. For a child
    of the root delta_i is the root's inner-loop error as measured (zero for a virtual
    root; several m/s while a JSBSim root rolls into its first turn, then a few tenths).
    For a deeper follower delta_i is the parent's departure from its steady velocity,
    unbounded while the chain above forms. The range itself is promised once the formation
    has formed (Theorem 2): from the time i and every follower above it have converged for
    good, i's own correction k1 ||sigma(e)|| is well below k1 and what delta_i remains fits
    in the difference, so v_i must lie in [command_min, command_max] with no widening.
    """
    f = flights(name)
    ticks = answered(f)
    formation = f.mission.formation
    bounds = f.mission.airspeed_bounds()  # with the mission's wind (docs/paper.md §8)
    seen, steady = seen_motion(f, ticks), steady_motion(f, ticks)
    time_s = f.guidance.time_s[ticks]
    for m in formation.tree.followers:
        b = bounds[m.name]
        commanded = f.guidance.commanded_airspeed_mps[ticks, f.guidance.column(m.name)]
        (v, w), (v_star, w_star) = seen[m.parent], steady[m.parent]
        delta = np.abs(v - v_star) + math.hypot(m.offset.forward_m, m.offset.right_m) * np.abs(w - w_star)
        slack = FLOAT64_REL * b.command_max_mps
        assert (commanded >= b.command_min_mps - delta - slack).all(), m.name
        assert (commanded <= b.command_max_mps + delta + slack).all(), m.name
        formed = time_s >= chain_converged_s(f, m.name)
        assert formed.any(), m.name
        assert commanded[formed].min() >= b.command_min_mps and commanded[formed].max() <= b.command_max_mps, m.name
        # and the range fits the envelope, so a command inside it is never clamped
        envelope = f.mission.vehicle(m.name).envelope
        assert envelope.min_airspeed_mps <= b.command_min_mps and b.command_max_mps <= envelope.max_airspeed_mps, m.name


@pytest.mark.parametrize("name", ALL)
def test_airspeed_commands_are_sent_and_flown_unclamped(flights, name):
    """The law's airspeed never left the autopilot's AIRSPEED_MIN..AIRSPEED_MAX (so the
    guidance never had to clamp what it sent), and every vehicle flies the airspeed target
    in force, to float32 rounding, at every tick after its first command: the envelope never
    had to clamp it (truth.npz's ``clamped`` also counts bank clamps, so the flown value
    itself is compared)."""
    f = flights(name)
    ticks = answered(f)
    time_s = f.guidance.time_s[ticks]
    sent_all = guidance_columns(f, "sent_airspeed_mps")["sent_airspeed_mps"]
    for spec in f.mission.vehicles:
        column = f.guidance.column(spec.name)
        sent, commanded = sent_all[ticks, column], f.guidance.commanded_airspeed_mps[ticks, column]
        in_force = np.isfinite(sent)
        assert in_force[-1], f"{spec.name} never got an airspeed command"
        low, high = spec.envelope.min_airspeed_mps, spec.envelope.max_airspeed_mps
        outside = in_force & ((commanded < low) | (commanded > high))
        assert not outside.any(), f"{spec.name}: the law left {low}-{high} m/s at {time_s[outside][:5]} s"
        flown = f.truth.flown_airspeed_mps[ticks + 1, f.truth.vehicle(spec.name)]
        clamped = in_force & (np.abs(flown - sent) > FLOAT32_REL * np.abs(sent))
        assert not clamped.any(), f"{spec.name} clamped at {time_s[clamped][:5]} s"
