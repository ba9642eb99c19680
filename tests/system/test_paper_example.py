"""The paper's simulation (Sec. V-A, docs/paper.md §7) and the counterexample in the remark
after Proposition 4."""

import math

import numpy as np
import pytest

from aircraft import Unicycle
from guidance.law import (
    FormationSpec,
    FormationTree,
    LeaderProfile,
    Member,
    Offset,
    Pose,
    Saturation,
    SaturationKind,
    Segment,
    TrackerGains,
    compose,
    relative,
)
from sitl.inprocess import paper_example, simulate

V0, W0 = 0.06, 0.05  # Sec. V-A


@pytest.fixture(scope="module")
def record():
    return paper_example.run(400.0)


def test_relative_positions_converge_to_the_task(record):
    k = len(record.time_s) - 1
    g = {n: record.pose(n, k) for n in record.names}
    r01, r12 = relative(g["v0"], g["v1"]), relative(g["v1"], g["v2"])
    assert (r01.x_m, r01.y_m) == pytest.approx((-0.1, -0.1), abs=1e-9)  # p_bar_01
    assert (r12.x_m, r12.y_m) == pytest.approx((0.0, 0.2), abs=1e-9)  # p_bar_12
    for follower in ("v1", "v2"):
        assert record.distance_to_target_m(follower)[-1] < 1e-9


def test_steady_speeds_are_what_prop_1_predicts(record):
    # eq. (14): v_i = ||(v_j - omega_j y_bar, omega_j x_bar)||, each follower turning at omega0
    v1 = math.hypot(V0 - W0 * (-0.1), W0 * (-0.1))  # p_bar_01 = (-0.1, -0.1)
    v2 = math.hypot(v1 - W0 * 0.2, W0 * 0.0)  # p_bar_12 = (0, 0.2)
    # eq. (9): the steady relative headings
    theta01 = math.atan2(W0 * -0.1, V0 - W0 * -0.1)
    k = len(record.time_s) - 1
    speeds = record.airspeed_mps[k]
    assert speeds[record.column("v0")] == pytest.approx(V0, abs=1e-12)
    assert speeds[record.column("v1")] == pytest.approx(v1, abs=1e-9)
    assert speeds[record.column("v2")] == pytest.approx(v2, abs=1e-9)
    assert record.turn_rate_rps[k] == pytest.approx([W0] * 3, abs=1e-9)
    g0, g1 = record.pose("v0", k), record.pose("v1", k)
    assert relative(g0, g1).theta_rad == pytest.approx(theta01, abs=1e-9)


def test_commanded_and_flown_speeds_stay_positive(record):
    assert np.nanmin(record.commanded_airspeed_mps) > 0
    assert record.airspeed_mps.min() > 0


SLOW_V0_MPS = 1.0
# S-turns: v0/omega0 changes between segments, so theta_bar_01 changes
VARYING = LeaderProfile(
    (Segment(150, SLOW_V0_MPS, 0.05), Segment(150, SLOW_V0_MPS, -0.08), Segment(150, SLOW_V0_MPS, 0.02))
)
P01 = Offset(-3.0, -4.0)
P12 = Offset(-2.0, 5.0)


def fly(tree):
    gains = TrackerGains(0.5, 1.0, Saturation(SaturationKind.RADIAL, 1.0))
    spec = FormationSpec(tree, VARYING, gains)
    starts = {"0": (0.0, 0.0, 0.0), "1": (-3.0, -4.0, 0.0), "2": (-6.0, 1.0, 0.0)}
    vehicles = {n: Unicycle(n, x, y, h, SLOW_V0_MPS, physics_dt_s=0.05) for n, (x, y, h) in starts.items()}
    record = simulate(spec, vehicles, VARYING.duration_s, 0.05)
    ends = [int(round(t / 0.05)) for t in (149.0, 299.0, 449.0)]  # the end of each segment
    d02 = [math.dist(*(record.pose(n, k).position for n in ("0", "2"))) for k in ends]
    d12 = [math.dist(*(record.pose(n, k).position for n in ("1", "2"))) for k in ends]
    return d02, d12


def test_chained_offsets_give_a_time_varying_distance_the_adjoint_orbit_keeps_it():
    # Remark after Prop 4: with 0 -> 1 -> 2 tasks g_bar_01, g_bar_12 and a time-varying
    # theta_bar_01, g0^-1 g2 -> g_bar_01 g_bar_12 and ||p2 - p0|| varies.
    chained, _ = fly(FormationTree((Member("0"), Member("1", "0", P01), Member("2", "1", P12))))
    assert max(chained) - min(chained) > 0.1
    # Adjoint-orbit construction (Prop 1, Prop 4): task g_bar_02 fixed in frame 0, composed
    # once from the two offsets at theta = 0, so ||p_bar_02|| and ||p_bar_02 - p_bar_01|| hold.
    composed = compose(Pose(0.0, P01.forward_m, P01.right_m), Pose(0.0, P12.forward_m, P12.right_m))
    p02 = Offset(composed.x_m, composed.y_m)
    d02, d12 = fly(FormationTree((Member("0"), Member("1", "0", P01), Member("2", "0", p02))))
    assert d02 == pytest.approx([math.hypot(p02.forward_m, p02.right_m)] * 3, abs=1e-6)
    # Prop 4 (iii): the distance between followers is constant too
    assert d12 == pytest.approx([math.hypot(p02.forward_m - P01.forward_m, p02.right_m - P01.right_m)] * 3, abs=1e-6)
