"""Leader loss and re-parenting: the links the formation flies when some vehicles are lost.

Slots. At a steady point of the root's profile (v0, omega0) every follower flies its
adjoint orbit, g_i = g_j g_bar_ji (Proposition 1, eq. (19)), so its pose in the root's
frame is the product of the task poses along its path from the root,

    G_root = e,    G_i = G_j g_bar_ji(v_j, omega_j),

with each parent's steady (v_j, omega_j) from eq. (14) (:func:`guidance.law.formation.steady_velocities`).
A follower i re-parented to a living ancestor (or any other living member) a is given the
composed offset: the position part of G_a^-1 G_i. For a strict formation (v0/omega0
constant, Prop 2 (i), Prop 5) every member turns about one centre at omega0, so G_a^-1 G_i
is itself a steady task pose of a: its heading part is theta_bar(v_a, omega_a, offset) of
eq. (9), the adjoint orbit of a at that offset is exactly G_i's slot, and the shape is
unchanged. For a weak formation theta_bar varies with v0/omega0 and the composed offset is
the one of the profile's current point.

Loss of a flown root. Its successor (the mission's, else the root's first child) follows
the root's profile continued from the root's last known pose (a virtual leader, the
continued profile, named :data:`PROFILE` in the links) at its own slot; the root's other
descendants re-parent to the successor. The continued profile is never lost and stays for
the rest of the run: a root that comes back follows it at offset zero.

Return, with hysteresis. A vehicle that comes back rejoins at once as a follower (of its
own parent, or that parent's nearest living ancestor; a returning root of the continued
profile), but gets its children back only once it has been within the mission's tolerance
of its own slot for :data:`REJOIN_HOLD_S` without a break. After that only a new loss takes
them away again: a rejoined vehicle's error is not watched, so children do not flap
between a parent and its ancestor when the parent's error crosses the tolerance.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence, Set
from dataclasses import dataclass

from guidance.law.adjoint import Offset, task_pose
from guidance.law.formation import steady_velocities
from guidance.law.profile import LeaderProfile, ProfileSample
from guidance.law.se2 import IDENTITY, Pose, compose, relative
from guidance.law.tree import FormationTree, Link

#: The name of the continued profile (a virtual leader) in the effective links.
PROFILE = "(profile)"
#: How long a returned vehicle must stay within the tolerance of its slot, s, before it gets
#: its children back: 2 s is 20 guidance ticks at 10 Hz, long enough that one good sample
#: on the way in does not count, short against the ~30-60 s a follower takes to re-converge.
REJOIN_HOLD_S = 2.0


@dataclass(frozen=True)
class Event:
    """A change of the formation: at time_s, s, ``vehicle`` was ``kind`` (lost, returned,
    rejoined, succeeded, reparented), its parent going from ``from_parent`` to ``to_parent``
    (None: none, e.g. a lost vehicle), because ``why``."""

    time_s: float
    vehicle: str
    kind: str
    from_parent: str | None
    to_parent: str | None
    why: str

    def line(self) -> str:
        """The event as one line of text."""
        return (f"{self.time_s:.2f} s: {self.vehicle} {self.kind} "
                f"({self.from_parent or '-'} -> {self.to_parent or '-'}): {self.why}")


def slot_poses(tree: FormationTree, root: ProfileSample) -> dict[str, Pose]:
    """Every member's steady pose G_i in the root's frame at the profile point ``root``
    (eq. (19) chained along the tree; :data:`PROFILE` and the root at the identity)."""
    velocities = steady_velocities(tree, root)
    poses = {PROFILE: IDENTITY, tree.root.name: IDENTITY}
    for link in tree.links:
        v, w = velocities[link.parent]
        poses[link.name] = compose(poses[link.parent], task_pose(v, w, link.offset))
    return poses


def composed_offset(poses: Mapping[str, Pose], parent: str, child: str) -> Offset:
    """``child``'s slot seen from ``parent``'s body frame: the position of G_parent^-1 G_child, m."""
    g = relative(poses[parent], poses[child])
    return Offset(g.x_m, g.y_m)


def successor_order(tree: FormationTree, successor: str | None) -> tuple[str, ...]:
    """Who takes a lost root's place, in order: ``successor`` (default: the root's first
    child in file order), then the other members, parents first."""
    first = successor if successor is not None else (tree.children(tree.root.name) or (tree.root,))[0].name
    return (first, *(m.name for m in tree.followers if m.name != first))


def effective_links(
    tree: FormationTree,
    poses: Mapping[str, Pose],
    lost: Set[str],
    rejoining: Set[str],
    profile_active: bool,
    order: Sequence[str],
) -> tuple[Link, ...]:
    """The links flown with ``lost`` vehicles (not flown at all) and ``rejoining`` ones
    (flown, but nobody's parent yet); parents first. With ``profile_active`` (a flown root
    was lost) the root's place is taken by the first of ``order`` not lost, or by the
    root itself once it is back and rejoined."""
    absent = set(lost) | set(rejoining)
    root = tree.root.name
    acting = root
    if profile_active and root in absent:
        acting = next((n for n in order if n not in absent), None) or next((n for n in order if n not in lost), PROFILE)
    links: list[Link] = []
    if profile_active and acting != PROFILE:
        links.append(Link(acting, PROFILE, composed_offset(poses, PROFILE, acting)))
    if profile_active and root in rejoining:
        links.append(Link(root, PROFILE, Offset(0.0, 0.0)))
    for member in tree.followers:
        if member.name in lost or member.name == acting:
            continue
        ancestor = member.parent
        while ancestor is not None and ancestor in absent:
            ancestor = tree.member(ancestor).parent
        parent = ancestor or acting  # past a lost root: its successor
        if parent == member.parent and member.offset is not None:
            links.append(Link(member.name, parent, member.offset))  # its own link: the mission's offset, as given
        else:
            links.append(Link(member.name, parent, composed_offset(poses, parent, member.name)))
    return _parents_first(links)


def _parents_first(links: list[Link]) -> tuple[Link, ...]:
    """``links`` ordered so that every parent comes before its children."""
    children = {link.name for link in links}
    placed = {link.parent for link in links if link.parent not in children}
    ordered: list[Link] = []
    while len(ordered) < len(links):
        ready = [link for link in links if link.parent in placed and link.name not in placed]
        if not ready:
            raise ValueError(f"the links {links} have a cycle")
        ordered += ready
        placed.update(link.name for link in ready)
    return tuple(ordered)


class Reparenter:
    """The formation's effective links as vehicles are lost and come back.

    tree, profile: the mission's. successor: who takes a lost root's place (None: the
    root's first child). flown_root: whether the root is an aircraft (a virtual leader is
    never lost). tolerance_m: the mission's convergence tolerance, m, for a returned
    vehicle to get its children back."""

    def __init__(self, tree: FormationTree, profile: LeaderProfile, successor: str | None = None,
                 flown_root: bool = True, tolerance_m: float = 5.0, rejoin_hold_s: float = REJOIN_HOLD_S) -> None:
        if successor is not None and successor not in {m.name for m in tree.followers}:
            raise ValueError(f"successor {successor!r} is not a follower of the formation")
        self.tree = tree
        self.profile = profile
        self.flown_root = flown_root
        self.tolerance_m = tolerance_m
        self.rejoin_hold_s = rejoin_hold_s
        self.order = successor_order(tree, successor)
        self.lost: set[str] = set()
        self.rejoining: dict[str, float | None] = {}  # name -> since when within the tolerance, s
        self.profile_active = False
        self._poses: dict[tuple[float, float], dict[str, Pose]] = {}
        self._parents = {link.name: link.parent for link in tree.links}
        self.links: tuple[Link, ...] = tree.links

    def parent_of(self, name: str) -> str | None:
        """``name``'s effective parent now (None: the acting root, or lost)."""
        return self._parents.get(name)

    def update(self, time_s: float, lost: Mapping[str, str], slot_errors_m: Mapping[str, float]) -> list[Event]:
        """Take the vehicles lost now (name -> why) and every follower's distance to its
        slot, m; returns what changed. Call once per tick, before the commands."""
        events: list[Event] = []
        for name in sorted(set(lost) - self.lost):
            if name == self.tree.root.name and not self.flown_root:
                continue  # a virtual leader is never lost
            events.append(Event(time_s, name, "lost", self._parents.get(name), None, lost[name]))
            self.lost.add(name)
            self.rejoining.pop(name, None)
            if name == self.tree.root.name:
                self.profile_active = True
        for name in sorted(self.lost - set(lost)):
            self.lost.discard(name)
            self.rejoining[name] = None
            events.append(Event(time_s, name, "returned", None, None, "alive again"))
        for name, since in list(self.rejoining.items()):
            error = slot_errors_m.get(name)
            if error is None or error > self.tolerance_m:
                self.rejoining[name] = None
            elif since is None:
                self.rejoining[name] = time_s
            if (since := self.rejoining[name]) is not None and time_s - since >= self.rejoin_hold_s - 1e-9:
                del self.rejoining[name]
                events.append(Event(time_s, name, "rejoined", self._parents.get(name), self._parents.get(name),
                                    f"within {self.tolerance_m:g} m of its slot for {self.rejoin_hold_s:g} s"))
        return events + self._relink(time_s)

    def _relink(self, time_s: float) -> list[Event]:
        s = self.profile.sample(time_s)
        key = (s.speed_mps, s.turn_rate_rps)
        poses = self._poses.get(key)
        if poses is None:
            poses = self._poses[key] = slot_poses(self.tree, ProfileSample(*key))
        self.links = effective_links(self.tree, poses, self.lost, set(self.rejoining), self.profile_active, self.order)
        parents: dict[str, str] = {link.name: link.parent for link in self.links}
        events = []
        for name in (m.name for m in self.tree.members):
            before, after = self._parents.get(name), parents.get(name)
            if before == after or name in self.lost or after is None:
                continue
            kind = "succeeded" if after == PROFILE and name != self.tree.root.name else "reparented"
            events.append(Event(time_s, name, kind, before, after, self._why(name, before, after)))
        self._parents = parents
        return events

    def _why(self, name: str, before: str | None, after: str) -> str:
        if after == PROFILE and name != self.tree.root.name:
            return f"root {self.tree.root.name} lost: flies the continued profile from its own slot"
        if before is not None and (before in self.lost or before in self.rejoining):
            return f"parent {before} lost"
        if before is None:
            return "back in the formation"
        return f"{after} is back at its slot"
