"""Tree validation (Sec. IV-C: one root, every follower exactly one existing parent,
no cycles, unique names), each fault named with its vehicle."""

import pytest

from guidance.law import FormationTree, Member, Offset, TreeError

OFF = Offset(-50.0, 50.0)


def problems(*members):
    with pytest.raises(TreeError) as info:
        FormationTree(members)
    return info.value.problems


def test_a_valid_tree_orders_parents_before_children():
    tree = FormationTree((Member("c", "b", OFF), Member("b", "a", OFF), Member("a"), Member("d", "a", OFF)))
    assert tree.root.name == "a"
    assert tree.names.index("b") < tree.names.index("c")
    assert tree.depth("c") == 2 and tree.path_to_root("c") == ("c", "b", "a")
    assert not tree.is_star
    assert [m.name for m in tree.children("a")] == ["b", "d"]


def test_missing_root():
    assert problems(Member("a", "b", OFF), Member("b", "a", OFF))[0][1].startswith("no root")


def test_second_root_is_named():
    assert ("b", "a second root (already 'a'): every follower needs a parent") in problems(Member("a"), Member("b"))


def test_unknown_parent_is_named():
    assert ("b", "parent 'ghost' is not a vehicle of the formation") in problems(Member("a"), Member("b", "ghost", OFF))


def test_duplicate_name():
    assert ("b", "the name is used by more than one vehicle") in problems(
        Member("a"), Member("b", "a", OFF), Member("b", "a", OFF)
    )


def test_cycle_is_reported_with_its_members():
    found = problems(Member("a"), Member("b", "c", OFF), Member("c", "b", OFF))
    cycles = [why for _, why in found if "cycle" in why]
    assert len(cycles) == 1 and "b" in cycles[0] and "c" in cycles[0]


def test_self_parent():
    found = problems(Member("a"), Member("b", "b", OFF))
    assert ("b", "a vehicle cannot be its own parent") in found


def test_follower_without_offset_and_root_with_offset():
    found = problems(Member("a", None, OFF), Member("b", "a", None))
    assert ("a", "the root has no parent, so it takes no offset") in found
    assert ("b", "a follower needs an offset from its parent") in found


def test_every_problem_is_reported_at_once():
    found = problems(Member("a"), Member("b"), Member("c", "ghost", OFF), Member("c", "a", OFF))
    assert {name for name, _ in found} == {"b", "c"}
    assert len(found) == 3
