"""Re-parenting without I/O (guidance/law/reparent.py): composed offsets, chains, a lost root
and its successor, returns with hysteresis, and the controller flying the links."""

import math

import pytest

from guidance.law import (
    PROFILE,
    REJOIN_HOLD_S,
    FormationController,
    FormationSpec,
    FormationTree,
    LeaderProfile,
    Member,
    Motion,
    Offset,
    Pose,
    ProfileSample,
    Reparenter,
    Saturation,
    SaturationKind,
    Segment,
    TrackerGains,
    compose,
    composed_offset,
    effective_links,
    follower_target,
    relative,
    slot_poses,
    steady_velocities,
    successor_order,
    task_pose,
    theta_bar,
)

# the depth-2 tree of missions/strict_tree_c172p.toml, and one more level below left_outer
STRICT = ProfileSample(45.0, math.radians(4.0))
TREE = FormationTree((
    Member("lead"),
    Member("left", "lead", Offset(-60.0, -60.0)),
    Member("right", "lead", Offset(-60.0, 60.0)),
    Member("left_outer", "left", Offset(-60.0, -60.0)),
    Member("right_inner", "right", Offset(-60.0, 60.0)),
    Member("tail", "left_outer", Offset(-40.0, 0.0)),
))
PROFILE_STRICT = LeaderProfile((Segment(1000.0, STRICT.speed_mps, STRICT.turn_rate_rps),))
TOLERANCE_M = 5.0


def links_of(reparenter: Reparenter) -> dict[str, tuple[str, Offset]]:
    return {link.name: (link.parent, link.offset) for link in reparenter.links}


def world_slots(root: Pose) -> dict[str, Pose]:
    """Every member's steady pose in the world with the root at ``root`` (eq. (19) chained)."""
    return {name: compose(root, pose) for name, pose in slot_poses(TREE, STRICT).items()}


def steady_motion(name: str, pose: Pose) -> Motion:
    v, w = steady_velocities(TREE, STRICT)[name]
    return Motion(pose.theta_rad, pose.x_m, pose.y_m, v, w, 0.0, 0.0)


def test_a_composed_offset_is_an_exact_steady_task_of_the_ancestor_in_a_strict_formation():
    # Prop 5: all turn about one centre at omega0, so G_a^-1 G_i is a steady task pose of a:
    # its heading is eq. (9)'s theta_bar at the composed offset, to rounding
    poses = slot_poses(TREE, STRICT)
    velocities = steady_velocities(TREE, STRICT)
    for ancestor, child in (("lead", "left_outer"), ("lead", "tail"), ("left", "tail"), ("left", "right")):
        offset = composed_offset(poses, ancestor, child)
        g = relative(poses[ancestor], poses[child])
        assert theta_bar(*velocities[ancestor], offset) == pytest.approx(g.theta_rad, abs=1e-12)


def test_the_target_at_a_composed_offset_is_the_slot_the_lost_parent_gave():
    # with every vehicle on its slot, the adjoint orbit (19) of the grandparent at the composed
    # offset is where the parent's orbit was: re-parenting moves no target (to rounding)
    slots = world_slots(Pose(0.7, 1200.0, -340.0))
    for lost, child in (("left", "left_outer"), ("right", "right_inner")):
        grand = TREE.member(lost).parent
        via_parent, _ = follower_target(steady_motion(lost, slots[lost]), TREE.member(child).offset)
        via_grand, _ = follower_target(steady_motion(grand, slots[grand]), composed_offset(slot_poses(TREE, STRICT),
                                                                                             grand, child))
        assert (via_grand.north_m, via_grand.east_m) == pytest.approx((via_parent.north_m, via_parent.east_m),
                                                                      abs=1e-9)
        assert via_grand.heading_rad == pytest.approx(via_parent.heading_rad, abs=1e-12)
        assert via_grand.speed_mps == pytest.approx(via_parent.speed_mps, rel=1e-12)


def test_a_direct_child_keeps_its_mission_offset_exactly():
    links = effective_links(TREE, slot_poses(TREE, STRICT), set(), set(), False, successor_order(TREE, None))
    assert {link.name: (link.parent, link.offset) for link in links} == {
        link.name: (link.parent, link.offset) for link in TREE.links}


def test_a_chain_of_lost_parents_goes_to_the_nearest_living_ancestor():
    poses = slot_poses(TREE, STRICT)
    order = successor_order(TREE, None)
    links = {k.name: (k.parent, k.offset) for k in effective_links(TREE, poses, {"left", "left_outer"}, set(), False,
                                                                    order)}
    assert "left" not in links and "left_outer" not in links  # the lost are not flown
    assert links["tail"] == ("lead", composed_offset(poses, "lead", "tail"))
    assert links["right_inner"] == ("right", Offset(-60.0, 60.0))
    # the composed offset is the chain's product: g_bar_left g_bar_left_outer g_bar_tail
    v, w = steady_velocities(TREE, STRICT)["lead"]
    chained = compose(task_pose(v, w, Offset(-60.0, -60.0)), relative(poses["left"], poses["tail"]))
    assert (links["tail"][1].forward_m, links["tail"][1].right_m) == pytest.approx((chained.x_m, chained.y_m),
                                                                                 abs=1e-9)


def test_parents_come_before_their_children():
    r = Reparenter(TREE, PROFILE_STRICT)
    r.update(1.0, {"lead": "switched to RTL", "left": "switched to RTL"}, {})
    placed = {PROFILE}
    for link in r.links:
        assert link.parent in placed, link
        placed.add(link.name)


def test_a_lost_parent_s_children_re_parent_and_events_say_who_to_whom_and_why():
    r = Reparenter(TREE, PROFILE_STRICT)
    assert r.update(0.0, {}, {}) == []
    events = r.update(10.0, {"left": "no telemetry for 2 s"}, {})
    assert [(e.vehicle, e.kind, e.from_parent, e.to_parent) for e in events] == [
        ("left", "lost", "lead", None), ("left_outer", "reparented", "left", "lead")]
    assert events[0].why == "no telemetry for 2 s" and events[1].why == "parent left lost"
    assert events[1].time_s == 10.0 and "left_outer reparented (left -> lead)" in events[1].line()
    assert links_of(r)["tail"] == ("left_outer", Offset(-40.0, 0.0))  # its own parent lives


def test_a_lost_root_is_replaced_by_its_first_child_on_the_continued_profile():
    r = Reparenter(TREE, PROFILE_STRICT)
    events = r.update(5.0, {"lead": "switched to RTL"}, {})
    poses = slot_poses(TREE, STRICT)
    links = links_of(r)
    assert r.profile_active
    assert links["left"] == (PROFILE, Offset(-60.0, -60.0))  # the root's slot was the profile's: its own
    assert links["right"] == ("left", composed_offset(poses, "left", "right"))
    assert links["left_outer"] == ("left", Offset(-60.0, -60.0))
    assert [(e.vehicle, e.kind) for e in events] == [("lead", "lost"), ("left", "succeeded"), ("right", "reparented")]


def test_a_named_successor_takes_over_and_a_lost_successor_passes_it_on():
    r = Reparenter(TREE, PROFILE_STRICT, successor="right")
    r.update(5.0, {"lead": "switched to LOITER"}, {})
    assert links_of(r)["right"] == (PROFILE, Offset(-60.0, 60.0))
    assert links_of(r)["left"][0] == "right"
    r.update(6.0, {"lead": "switched to LOITER", "right": "no telemetry for 2 s"}, {})
    links = links_of(r)
    assert links["left"] == (PROFILE, Offset(-60.0, -60.0))  # next in order: the other child
    assert links["right_inner"] == ("left", composed_offset(slot_poses(TREE, STRICT), "left", "right_inner"))
    with pytest.raises(ValueError, match="'nobody' is not a follower"):
        Reparenter(TREE, PROFILE_STRICT, successor="nobody")


def test_a_virtual_root_is_never_lost():
    r = Reparenter(TREE, PROFILE_STRICT, flown_root=False)
    assert r.update(5.0, {"lead": "no telemetry for 2 s"}, {}) == []
    assert not r.profile_active and r.links == TREE.links


def test_a_returned_parent_gets_its_children_back_after_holding_its_slot():
    r = Reparenter(TREE, PROFILE_STRICT)
    r.update(10.0, {"left": "switched to RTL"}, {})
    events = r.update(20.0, {}, {"left": 50.0})
    assert [(e.vehicle, e.kind, e.to_parent) for e in events] == [("left", "returned", None),
                                                                  ("left", "reparented", "lead")]
    assert links_of(r)["left"] == ("lead", Offset(-60.0, -60.0))  # flown again at once, at its own slot
    assert links_of(r)["left_outer"][0] == "lead"  # but not a parent yet
    r.update(30.0, {}, {"left": TOLERANCE_M - 0.1})
    assert r.update(30.0 + 0.5 * REJOIN_HOLD_S, {}, {"left": TOLERANCE_M + 0.1}) == []  # a break restarts the hold
    back_s = 31.0 + 0.5 * REJOIN_HOLD_S
    r.update(back_s, {}, {"left": 1.0})
    assert r.update(back_s + 0.9 * REJOIN_HOLD_S, {}, {"left": 1.0}) == []
    events = r.update(back_s + REJOIN_HOLD_S, {}, {"left": 1.0})
    assert [(e.vehicle, e.kind, e.from_parent, e.to_parent) for e in events] == [
        ("left", "rejoined", "lead", "lead"), ("left_outer", "reparented", "lead", "left")]
    assert links_of(r)["left_outer"] == ("left", Offset(-60.0, -60.0))
    # once it has them, its error no longer matters: only a new loss takes them away
    assert r.update(40.0, {}, {"left": 100.0}) == []


def test_a_returning_root_follows_the_continued_profile_and_takes_the_formation_back():
    r = Reparenter(TREE, PROFILE_STRICT)
    r.update(5.0, {"lead": "switched to RTL"}, {})
    r.update(50.0, {}, {})
    assert links_of(r)["lead"] == (PROFILE, Offset(0.0, 0.0))
    assert links_of(r)["left"][0] == PROFILE
    r.update(60.0, {}, {"lead": 0.5})
    events = r.update(60.0 + REJOIN_HOLD_S, {}, {"lead": 0.5})
    assert {(e.vehicle, e.to_parent) for e in events if e.kind == "reparented"} == {("left", "lead"), ("right", "lead")}
    links = links_of(r)
    assert links["lead"] == (PROFILE, Offset(0.0, 0.0))  # the profile stays: it is never lost
    assert {name: links[name] for name in ("left", "right")} == {
        "left": ("lead", Offset(-60.0, -60.0)), "right": ("lead", Offset(-60.0, 60.0))}


def test_a_weak_formation_s_composed_offset_is_the_one_of_the_profile_s_current_point():
    profile = LeaderProfile((Segment(100.0, 45.0, math.radians(4.0)), Segment(100.0, 45.0, -math.radians(4.0), 30.0)))
    r = Reparenter(TREE, profile)
    r.update(50.0, {"left": "switched to RTL"}, {})
    before = links_of(r)["left_outer"][1]
    r.update(180.0, {"left": "switched to RTL"}, {})
    after = links_of(r)["left_outer"][1]
    assert before == composed_offset(slot_poses(TREE, profile.sample(50.0)), "lead", "left_outer")
    assert after == composed_offset(slot_poses(TREE, profile.sample(180.0)), "lead", "left_outer")
    assert after != before  # theta_bar of (9) changes sign with the turn


def test_the_controller_flies_the_links_it_is_given():
    gains = TrackerGains(5.0, 0.15, Saturation(SaturationKind.RADIAL, 60.0))
    controller = FormationController(FormationSpec(TREE, PROFILE_STRICT, gains))
    slots = world_slots(Pose(0.3, 0.0, 0.0))
    motions = {name: steady_motion(name, pose) for name, pose in slots.items() if name not in ("left", PROFILE)}
    r = Reparenter(TREE, PROFILE_STRICT)
    r.update(1.0, {"left": "switched to RTL"}, {})
    commands = controller.commands(1.0, motions, r.links)
    assert "left" not in commands and "lead" in commands  # the lost is not commanded; the root flies its profile
    target = commands["left_outer"].target
    assert target is not None
    slot = slots["left_outer"]
    assert math.hypot(target.north_m - slot.x_m, target.east_m - slot.y_m) < 1e-9
    # on its slot, with its steady velocity, the follower is commanded that velocity (Theorem 2)
    v, w = steady_velocities(TREE, STRICT)["left_outer"]
    assert commands["left_outer"].airspeed_mps == pytest.approx(v, rel=1e-9)
    assert commands["left_outer"].turn_rate_rps == pytest.approx(w, abs=1e-9)
    # with the root a follower of the continued profile, it gets no profile command of its own
    r.update(2.0, {"left": "switched to RTL", "lead": "switched to RTL"}, {})
    r.update(3.0, {"left": "switched to RTL"}, {})
    motions[PROFILE] = steady_motion("lead", slots["lead"])
    commands = controller.commands(3.0, motions, r.links)
    assert commands["lead"].target is not None
    lead_target = commands["lead"].target
    assert math.hypot(lead_target.north_m - slots["lead"].x_m, lead_target.east_m - slots["lead"].y_m) < 1e-9
