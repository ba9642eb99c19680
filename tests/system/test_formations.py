"""Section IV of the paper as missions on JSBSim aircraft: each mission's test asserts
the proposition it shows, from summary.json and the vehicles' tlogs.

Tolerances. "Constant" on a real aircraft means constant up to what its inner loop
lets through. At steady state the autopilot holds airspeed to within DV = 0.3 m/s and
the turn rate to within 2 % (docs/aircraft.md); the tracker answers a position error e
with a correction of k1 e / L in airspeed (eq. (2), linear part of the radial sigma),
so an airspeed shortfall of DV leaves a steady error of at most E_SS = DV L / k1 =
3.6 m for the c172p missions' k1 = 5 m/s, L = 60 m (the skywalker's, DV = 0.1 m/s,
k1 = 1.67-2 m/s, L = 12 m: 0.7 m), and two steady states (say, the
ends of a left and of a right turn) may differ by up to 2 E_SS = 7.2 m. Within one
steady state the error is a bias, not a motion: formed aircraft drift by a fraction of
DV times the airspeed time constant (about 5 s), well under 1 m.

Those are ceilings. What each mission actually leaves is smaller and the same on every
lockstep run (the runs repeat to the last digit), so each test holds each quantity it
compares below 1.5 times the value measured for that mission (:data:`MEASURED`), which
keeps a regression in guidance or in the inner loop from hiding under the ceiling.
"""

import numpy as np
import pytest
from steady_state import (
    chained_places,
    counterexample,
    follower_frame_places,
    formation_error_m,
    parallel,
    straight_line,
    strict,
    weak_star,
    weak_tree,
)

from guidance.law import FormationType

pytestmark = [pytest.mark.sitl, pytest.mark.jsbsim]

#: Each mission's steady-state quantities (the names steady_state.py gives them, in the
#: units the names carry), measured on one lockstep run with the guidance flying each
#: aircraft by a roll-only attitude target (bank atan(v omega / (kappa g)), kappa the
#: measured turn efficiency) and GUIDED_CHANGE_SPEED, every heading the air-relative track,
#: each parent's velocity the one it flies toward (docs/paper.md §9), printed by
#: ``PYTHONPATH=. python tests/steady_state.py`` from the repository root.
MEASURED = {
    "strict_tree_c172p": {"formation_error_m": 0.02153, "pair_spread_m": 0.1174, "airspeed_mps": 0.001257,
                          "turn_rate_rel": 0.0001788},
    "weak_star_c172p": {"formation_error_m": 0.7779, "place_m": 0.02759, "place_spread_m": 0.01474,
                        "distance_spread_m": 0.007726, "turn_m": 0.009536},
    "weak_tree_c172p": {"formation_error_m": 0.7779, "grandchild_m": 0.02363, "children_spread_m": 0.01367},
    "parallel_c172p": {"formation_error_m": 0.2155, "heading_rad": 0.0001166, "place_m": 0.0409},
    "straight_line_c172p": {"formation_error_m": 0.1865, "airspeed_mps": 0.0009763, "place_m": 0.214,
                            "ramp_spread_m": 0.9112},
    "counterexample_c172p": {"formation_error_m": 0.6065, "chained_place_m": 0.02346, "chained_distance_m": 0.02279,
                             "direct_place_m": 0.03075, "direct_distance_m": 0.03075, "direct_spread_m": 0.01576},
    "large_tree_c172p": {"formation_error_m": 0.02085, "pair_spread_m": 0.1392, "airspeed_mps": 0.001815,
                         "turn_rate_rel": 0.0002142},
    "j3cub_circle": {"formation_error_m": 0.009246, "pair_spread_m": 0.02798, "airspeed_mps": 0.0007688,
                     "turn_rate_rel": 0.0001151},
    "circle_skywalker": {"formation_error_m": 0.002408, "pair_spread_m": 0.04922, "airspeed_mps": 0.000295,
                         "turn_rate_rel": 3.118e-05},
    "strict_tree_skywalker": {"formation_error_m": 0.001689, "pair_spread_m": 0.03516, "airspeed_mps": 0.0003158,
                              "turn_rate_rel": 5.371e-05},
    "weak_star_skywalker": {"formation_error_m": 0.3951, "place_m": 0.01401, "place_spread_m": 0.01984,
                            "distance_spread_m": 0.005258, "turn_m": 0.0214},
    "weak_tree_skywalker": {"formation_error_m": 0.4755, "grandchild_m": 0.02347, "children_spread_m": 0.01252},
    "parallel_skywalker": {"formation_error_m": 0.1162, "heading_rad": 7.988e-05, "place_m": 0.02541},
    "straight_line_skywalker": {"formation_error_m": 0.1109, "airspeed_mps": 0.004662, "place_m": 0.1085,
                                "ramp_spread_m": 0.4227},
    "counterexample_skywalker": {"formation_error_m": 0.476, "chained_place_m": 0.02357,
                                 "chained_distance_m": 0.02237, "direct_place_m": 0.01529,
                                 "direct_distance_m": 0.01282, "direct_spread_m": 0.00731},
    "large_tree_skywalker": {"formation_error_m": 0.002621, "pair_spread_m": 0.1887, "airspeed_mps": 0.0005711,
                             "turn_rate_rel": 6.55e-05},
    "paper_example_skywalker": {"formation_error_m": 0.002139, "pair_spread_m": 0.01521, "airspeed_mps": 0.0003542,
                                "turn_rate_rel": 3.533e-05},
}
#: Allowed over the measured value.
MARGIN = 1.5


def tol(name: str, quantity: str) -> float:
    """The tolerance of ``quantity`` for mission ``name``: MARGIN times the measured value."""
    return MARGIN * MEASURED[name][quantity]


ALL = list(MEASURED)


@pytest.mark.parametrize("name", ALL)
def test_airspeed_stays_above_stall(flights, name):
    f = flights(name)
    for spec in f.mission.vehicles:
        truth = f.truth.airspeed_mps[:, f.truth.vehicle(spec.name)]
        assert truth.min() > spec.envelope.stall_airspeed_mps
        hud = [a for (a,) in f.log[spec.name]["VFR_HUD"].values()]
        assert min(hud) > spec.envelope.stall_airspeed_mps
    assert f.summary["ok"]


@pytest.mark.parametrize("name", ALL)
def test_steady_formation_error_is_what_the_mission_measured(flights, name):
    # RMS distance to the adjoint orbit over the last 20 %, within the mission's convergence tolerance
    f = flights(name)
    assert formation_error_m(f) < tol(name, "formation_error_m") < f.mission.tolerance_m


@pytest.mark.parametrize(
    ("name", "kind"),
    [("strict_tree_c172p", FormationType.STRICT), ("weak_star_c172p", FormationType.WEAK),
     ("weak_tree_c172p", FormationType.NOT_RIGID), ("parallel_c172p", FormationType.PARALLEL),
     ("straight_line_c172p", FormationType.STRAIGHT_LINE), ("counterexample_c172p", FormationType.NOT_RIGID),
     ("large_tree_c172p", FormationType.STRICT), ("j3cub_circle", FormationType.STRICT),
     ("circle_skywalker", FormationType.STRICT), ("strict_tree_skywalker", FormationType.STRICT),
     ("weak_star_skywalker", FormationType.WEAK), ("weak_tree_skywalker", FormationType.NOT_RIGID),
     ("parallel_skywalker", FormationType.PARALLEL), ("straight_line_skywalker", FormationType.STRAIGHT_LINE),
     ("counterexample_skywalker", FormationType.NOT_RIGID), ("large_tree_skywalker", FormationType.STRICT),
     ("paper_example_skywalker", FormationType.STRICT)],
)
def test_summary_names_the_formation_type(flights, name, kind):
    assert flights(name).summary["formation_type"] == kind.value


@pytest.mark.parametrize("name", ["strict_tree_c172p", "large_tree_c172p", "j3cub_circle", "circle_skywalker",
                                  "strict_tree_skywalker", "large_tree_skywalker", "paper_example_skywalker"])
def test_strict_formation_keeps_every_pair_fixed(flights, name):
    f = flights(name)
    assert f.summary["checks"]["converged"]
    measured = strict(f)
    # Definition 2 / Prop 2 (i): relative positions between any two vehicles are constant
    assert measured["pair_spread_m"] < tol(name, "pair_spread_m")
    # Prop 1 along the tree, eq. (14): each aircraft's steady speed from its parent's, at omega0
    assert measured["airspeed_mps"] < tol(name, "airspeed_mps")
    assert measured["turn_rate_rel"] < tol(name, "turn_rate_rel")


@pytest.mark.parametrize("name", ["weak_star_c172p", "weak_star_skywalker"])
def test_weak_formation_holds_positions_to_the_leader_but_not_between_followers(flights, name):
    f = flights(name)
    measured = weak_star(f)
    # Prop 4 (i): each follower's place in the leader's frame is its offset at every steady state
    assert measured["place_m"] < tol(name, "place_m")
    assert measured["place_spread_m"] < tol(name, "place_spread_m")
    # Prop 4 (iii): distances between followers stay constant
    assert measured["distance_spread_m"] < tol(name, "distance_spread_m")
    # Prop 4 (ii): b in a's frame is R(theta_bar_0a)^T (p_bar_0b - p_bar_0a), which turns with
    # theta_bar_0a between a right and a left turn, by far more than the measurement misses it
    followers = [m.name for m in f.mission.tree.followers]
    for i, a in enumerate(followers):
        for b in followers[i + 1:]:
            predicted = follower_frame_places(f, a, b)
            assert np.linalg.norm(predicted[1] - predicted[0]) > 3 * tol(name, "turn_m")
    assert measured["turn_m"] < tol(name, "turn_m")


@pytest.mark.parametrize("name", ["weak_tree_c172p", "weak_tree_skywalker"])
def test_varying_leader_on_a_tree_loses_the_rigid_shape(flights, name):
    # necessity in Prop 2 (i): the grandchild's place in the leader's frame is
    # p_bar_01 + R(theta_bar_01) p_bar_12, which moves as v0/omega0 changes
    f = flights(name)
    measured = weak_tree(f)
    assert measured["grandchild_m"] < tol(name, "grandchild_m")
    predicted = chained_places(f, "left", "left_back")
    assert np.linalg.norm(predicted[1] - predicted[0]) > 3 * tol(name, "grandchild_m")
    assert max(f.pair("lead", "left_back")["b_in_a_spread_m"]) > 3 * tol(name, "grandchild_m")
    # the leader's own children still hold their places (the star part is weak-rigid)
    assert measured["children_spread_m"] < tol(name, "children_spread_m")


@pytest.mark.parametrize("name", ["parallel_c172p", "parallel_skywalker"])
def test_parallel_formation_keeps_headings_synchronised_on_any_path(flights, name):
    # Prop 2 (ii): x_bar = 0 gives theta_bar = 0 whatever (v0, omega0) do
    f = flights(name)
    assert f.summary["checks"]["converged"]
    measured = parallel(f)
    assert measured["heading_rad"] < tol(name, "heading_rad")
    assert measured["place_m"] < tol(name, "place_m")


@pytest.mark.parametrize("name", ["straight_line_c172p", "straight_line_skywalker"])
def test_straight_line_formation_keeps_its_shape_while_the_leader_changes_speed(flights, name):
    # Prop 2 (iii): omega0 = 0, theta_bar = 0 and every v_i = v0 (eq. (14))
    f = flights(name)
    measured = straight_line(f)
    assert measured["airspeed_mps"] < tol(name, "airspeed_mps")
    assert measured["place_m"] < tol(name, "place_m")
    # through the ramps too: a parent's airspeed ramp a lags by tau a in each aircraft, which
    # the tracker meets with e = tau a L / k1 (c172p: tau = 5 s, a <= 0.17 m/s^2, L / k1 = 12 s:
    # at most about 10 m, and a pair's spread at most twice that; skywalker: tau = 3 s,
    # a <= 0.09 m/s^2, L / k1 = 7.2 s: about 2 m); the missions measure less
    assert measured["ramp_spread_m"] < tol(name, "ramp_spread_m")


@pytest.mark.parametrize("name", ["counterexample_c172p", "counterexample_skywalker"])
def test_chained_offsets_vary_the_distance_the_adjoint_orbit_keeps_it(flights, name):
    # remark after Prop 4: at every steady state "chained" sits at p_bar_01 + R(theta_bar_01)
    # p_bar_12 from the leader, a distance that changes with the turn's sign, while "direct",
    # on its adjoint orbit g0 g_bar_02 (Prop 1), stays at ||p_bar_02|| (200 m, 40 m on the skywalker)
    f = flights(name)
    measured = counterexample(f)
    assert measured["chained_place_m"] < tol(name, "chained_place_m")
    assert measured["chained_distance_m"] < tol(name, "chained_distance_m")
    distances = [np.linalg.norm(p) for p in chained_places(f, "wing", "chained")]
    assert abs(distances[1] - distances[0]) > 2 * tol(name, "chained_distance_m")
    assert measured["direct_place_m"] < tol(name, "direct_place_m")
    assert measured["direct_distance_m"] < tol(name, "direct_distance_m")
    assert measured["direct_spread_m"] < tol(name, "direct_spread_m")
