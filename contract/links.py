"""What a mission says of every aircraft's radio: loss, latency and jitter per direction
and per vehicle, in layers, and the seed of its draws (docs/links-and-faults.md). The
radio that applies them in simulation is :mod:`sitl.radio.radio`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, fields, replace
from enum import StrEnum
from typing import Any

#: ``[link] seed`` when the mission gives none.
DEFAULT_LINK_SEED = 1


class Direction(StrEnum):
    """A radio direction; the values are the mission keys and counter names."""

    UPLINK = "uplink"  # ground -> aircraft
    DOWNLINK = "downlink"  # aircraft -> ground


@dataclass(frozen=True)
class LinkSettings:
    """Some of a link's qualities; None inherits from the layer below (see :class:`LinkModel`).

    loss: probability a packet is lost, 0..1; latency_s: fixed delay, s; jitter_s: the
    width of the uniform extra delay, s.
    """

    loss: float | None = None
    latency_s: float | None = None
    jitter_s: float | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"link {f.name} must be a finite number, got {value!r}")
            if value < 0 or (f.name == "loss" and value > 1):
                bound = "in [0, 1]" if f.name == "loss" else ">= 0"
                raise ValueError(f"link {f.name} must be {bound}, got {value!r}")

    def over(self, below: LinkSettings) -> LinkSettings:
        """These settings where given, ``below``'s elsewhere."""
        return LinkSettings(*(getattr(below, f.name) if getattr(self, f.name) is None else getattr(self, f.name)
                              for f in fields(self)))


@dataclass(frozen=True)
class LinkLayer:
    """Settings for both directions, and for each direction on top of them."""

    both: LinkSettings = LinkSettings()
    uplink: LinkSettings = LinkSettings()
    downlink: LinkSettings = LinkSettings()

    def direction(self, direction: Direction) -> LinkSettings:
        """This layer's settings for ``direction``: the direction's over both."""
        own: LinkSettings = getattr(self, direction.value)
        return own.over(self.both)


@dataclass(frozen=True)
class LinkQuality:
    """One direction of one aircraft's radio, resolved: loss 0..1, latency_s and jitter_s, s."""

    loss: float = 0.0
    latency_s: float = 0.0
    jitter_s: float = 0.0

    @property
    def perfect(self) -> bool:
        """Nothing lost, nothing late."""
        return self.loss == 0 and self.latency_s == 0 and self.jitter_s == 0


@dataclass(frozen=True)
class LinkModel:
    """The mission's ``[link]``: a base layer, per-vehicle layers, and the seed.

    The quality of vehicle V's direction D is, from the bottom up: perfect; the base's
    both-directions settings; the base's D settings; V's both-directions settings; V's D
    settings. Each layer sets only the keys it gives.
    """

    base: LinkLayer = LinkLayer()
    vehicles: tuple[tuple[str, LinkLayer], ...] = ()
    seed: int = DEFAULT_LINK_SEED

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"link seed must be a non-negative integer, got {self.seed!r}")
        object.__setattr__(self, "vehicles", tuple((str(n), layer) for n, layer in self.vehicles))

    def quality(self, name: str, direction: Direction) -> LinkQuality:
        """The resolved quality of vehicle ``name``'s ``direction``."""
        settings = self.base.direction(direction)
        for vehicle, layer in self.vehicles:
            if vehicle == name:
                settings = layer.direction(direction).over(settings)
        perfect = LinkQuality()
        return LinkQuality(*(float(getattr(perfect, f.name) if getattr(settings, f.name) is None
                                   else getattr(settings, f.name)) for f in fields(LinkSettings)))

    def perfect_for(self, names: Iterable[str]) -> bool:
        """Whether every direction of every vehicle in ``names`` is perfect."""
        return all(self.quality(n, d).perfect for n in names for d in Direction)

    def with_base(self, settings: LinkSettings, seed: int | None = None) -> LinkModel:
        """This model with ``settings`` over its base both-directions values (``--link``)."""
        base = replace(self.base, both=settings.over(self.base.both))
        return replace(self, base=base, seed=self.seed if seed is None else seed)


_LINK_TEXT_KEYS = ("loss", "latency_s", "jitter_s", "seed")


def parse_link_text(text: str) -> tuple[LinkSettings, int | None]:
    """``loss=0.2,latency_s=0.2[,jitter_s=..][,seed=..]`` (``--link``) as settings and a seed;
    ValueError naming what was expected."""
    values: dict[str, Any] = {}
    for part in text.split(","):
        key, sep, raw = part.strip().partition("=")
        if not sep or key not in _LINK_TEXT_KEYS or key in values:
            raise ValueError(f"expected KEY=VALUE pairs with keys {', '.join(_LINK_TEXT_KEYS)} "
                             f"(each once), got {text!r}")
        try:
            values[key] = int(raw) if key == "seed" else float(raw)
        except ValueError:
            kind = "an integer" if key == "seed" else "a number"
            raise ValueError(f"{key}: expected {kind}, got {raw!r}") from None
    seed = values.pop("seed", None)
    if seed is not None and seed < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed}")
    return LinkSettings(**values), seed
