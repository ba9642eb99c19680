"""Directed-tree formations (paper Sec. IV-C, Proposition 5 and Theorem 2).

Every vehicle but the root has exactly one parent and a fixed body-frame offset from
it; each follower uses only its parent's pose and velocities.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

from guidance.law.adjoint import Offset


class TreeError(ValueError):
    """A formation tree that is not a tree; the message names the vehicle at fault.

    ``problems`` lists every fault found, each as (vehicle name, explanation).
    """

    def __init__(self, problems: list[tuple[str, str]]) -> None:
        self.problems = problems
        super().__init__("; ".join(f"vehicle {name!r}: {why}" for name, why in problems))


@dataclass(frozen=True)
class Member:
    """One vehicle of the formation: its name, its parent's name (None for the root) and
    its offset from the parent (None for the root)."""

    name: str
    parent: str | None = None
    offset: Offset | None = None


class Link(NamedTuple):
    """A follower, its parent and its offset from it: the tree edge parent -> name."""

    name: str
    parent: str
    offset: Offset


@dataclass(frozen=True)
class FormationTree:
    """A validated directed tree of :class:`Member`; ``members[0]`` is the root."""

    members: tuple[Member, ...]
    _by_name: dict[str, Member] = field(init=False, repr=False, compare=False)
    _links: tuple[Link, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        members = tuple(self.members)
        object.__setattr__(self, "members", members)
        problems = tree_problems(members)
        if problems:
            raise TreeError(problems)
        # put the root first and every parent before its children
        by_name = {m.name: m for m in members}
        order: list[Member] = []
        placed: set[str] = set()
        root = next(m for m in members if m.parent is None)
        frontier = [root]
        while frontier:
            m = frontier.pop(0)
            order.append(m)
            placed.add(m.name)
            frontier.extend(c for c in members if c.parent == m.name)
        object.__setattr__(self, "members", tuple(order))
        object.__setattr__(self, "_by_name", by_name)
        links = []
        for m in order[1:]:
            # tree_problems refuses a follower without a parent or an offset
            assert m.parent is not None
            assert m.offset is not None
            links.append(Link(m.name, m.parent, m.offset))
        object.__setattr__(self, "_links", tuple(links))

    @property
    def root(self) -> Member:
        """The vehicle that guides the formation (vehicle 0)."""
        return self.members[0]

    @property
    def names(self) -> tuple[str, ...]:
        """Names, root first, each parent before its children."""
        return tuple(m.name for m in self.members)

    @property
    def followers(self) -> tuple[Member, ...]:
        """All members but the root, parents first."""
        return self.members[1:]

    @property
    def links(self) -> tuple[Link, ...]:
        """Every follower as a :class:`Link`, parents first: its parent and offset, never None."""
        return self._links

    def member(self, name: str) -> Member:
        """The member called ``name``."""
        return self._by_name[name]

    def children(self, name: str) -> tuple[Member, ...]:
        """Direct followers of ``name``."""
        return tuple(m for m in self.members if m.parent == name)

    def depth(self, name: str) -> int:
        """Edges between ``name`` and the root."""
        d = 0
        while (parent := self.member(name).parent) is not None:
            name = parent
            d += 1
        return d

    def path_to_root(self, name: str) -> tuple[str, ...]:
        """``name``, its parent, ..., the root."""
        path = [name]
        while (parent := self.member(path[-1]).parent) is not None:
            path.append(parent)
        return tuple(path)

    @property
    def is_star(self) -> bool:
        """True when every follower's parent is the root."""
        return all(m.parent == self.root.name for m in self.followers)


def tree_problems(members: tuple[Member, ...]) -> list[tuple[str, str]]:
    """Every reason ``members`` is not a valid formation tree (empty when it is)."""
    problems: list[tuple[str, str]] = []
    seen: set[str] = set()
    for m in members:
        if not m.name:
            problems.append((m.name, "a vehicle needs a non-empty name"))
        if m.name in seen:
            problems.append((m.name, "the name is used by more than one vehicle"))
        seen.add(m.name)
    roots = [m for m in members if m.parent is None]
    if not roots:
        problems.append(("", "no root: exactly one vehicle must have no parent"))
    problems.extend(
        (extra.name, f"a second root (already {roots[0].name!r}): every follower needs a parent") for extra in roots[1:]
    )
    for m in members:
        if m.parent is None:
            if m.offset is not None:
                problems.append((m.name, "the root has no parent, so it takes no offset"))
            continue
        if m.parent not in seen:
            problems.append((m.name, f"parent {m.parent!r} is not a vehicle of the formation"))
        elif m.parent == m.name:
            problems.append((m.name, "a vehicle cannot be its own parent"))
        if m.offset is None:
            problems.append((m.name, "a follower needs an offset from its parent"))
    parents = {m.name: m.parent for m in members}
    reported: set[str] = set()
    for m in members:
        chain: list[str] = []
        name: str | None = m.name
        while name is not None and name in parents and name not in chain:
            chain.append(name)
            name = parents[name]
        if name is not None and name in chain and name not in reported and parents[name] != name:
            cycle = chain[chain.index(name):]
            reported.update(cycle)
            problems.append((name, "is in a cycle: " + " -> ".join([*cycle, name])))
    return problems
