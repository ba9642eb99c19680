"""A campaign file and the variants it names (docs/campaigns.md).

A campaign names a base mission and what varies, each by the mission key's dotted path
(``gains.k1_mps``, ``wind.east_mps``, ``vehicles.left.north_m``, ``link.loss``,
``leader.segments.0.airspeed_mps``): grids (``values = [...]``) and random draws
(``uniform = [low, high]`` or ``normal = [mean, std]``; ``disc = [r_low, r_high]`` draws a
point of a plane, two keys at once) taken ``samples`` times. The runs
are every grid point times every sample. One seed makes the whole campaign: sample k's
draws come from a generator seeded with (seed, k) alone, so a run's parameters do not
depend on how many samples there are or which ran first. Every variant is validated as a
mission before anything flies; the first bad one is named with its parameters.
"""

from __future__ import annotations

import copy
import itertools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from guidance.mission import Mission, MissionError, Reader, type_name
from sitl.mission import parse_mission

CAMPAIGN_KEYS = {"name", "mission", "seed", "samples", "transport", "keep_rrd", "cpus_per_run"}
#: How each run is flown: bridge and guidance processes over loopback UDP (as ``formation
#: run``), or the same two in one process, the datagrams passed in memory.
TRANSPORTS = ("mavlink", "in_process")
MAX_SEED = 2**63 - 1
#: More runs than any machine or cluster here would fly: a typo, not a campaign.
MAX_SAMPLES = 1_000_000
VARY_KEYS = {"key", "keys", "values", "uniform", "normal", "disc", "centre", "spread"}
_DRAWS = ("uniform", "normal", "disc")
#: How a disc draw spreads its points: evenly over the area, or evenly in radius.
SPREADS = ("area", "radius")


@dataclass(frozen=True)
class Axis:
    """One varied key: a grid of ``values``, or a draw (``kind`` uniform or normal, with
    its two ``parameters``: low and high, or mean and standard deviation). A ``disc`` draw
    sets two keys, ``key`` and ``second_key``, to a point at a distance between
    ``parameters`` (low, high) from ``centre``, in a uniform direction, spread evenly over
    the area or in radius."""

    key: str
    values: tuple[Any, ...] = ()
    kind: str = ""
    parameters: tuple[float, float] = (0.0, 0.0)
    second_key: str = ""
    centre: tuple[float, float] = (0.0, 0.0)
    spread: str = "area"

    @property
    def drawn(self) -> bool:
        return bool(self.kind)

    @property
    def keys(self) -> tuple[str, ...]:
        """The mission keys this axis sets (two for a disc)."""
        return (self.key, self.second_key) if self.second_key else (self.key,)


@dataclass(frozen=True)
class Variant:
    """One run of a campaign: its index, the sample it draws from, and the value of every
    varied key (in the file's order)."""

    index: int
    sample: int
    parameters: dict[str, Any]

    def describe(self) -> str:
        return ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}" for k, v in self.parameters.items())


@dataclass(frozen=True)
class Campaign:
    """A validated campaign: its file, name, base mission (path and parsed TOML), seed,
    samples, axes, how its runs are flown (one of :data:`TRANSPORTS`), whether each
    keeps its Rerun recording, and the CPUs Ray reserves for each run."""

    path: str
    name: str
    mission_path: str
    mission_data: dict[str, Any]
    seed: int
    samples: int
    axes: tuple[Axis, ...]
    transport: str = "mavlink"
    keep_rrd: bool = False
    cpus_per_run: float = 1.0

    @property
    def keys(self) -> list[str]:
        """Every varied mission key, in the file's order (a disc's two in its order)."""
        return [k for a in self.axes for k in a.keys]

    def variants(self) -> list[Variant]:
        """Every run: the grid points (file order, last key fastest) times the samples."""
        grids = [a for a in self.axes if not a.drawn]
        draws = [a for a in self.axes if a.drawn]
        samples = self.samples if draws else 1
        found: list[Variant] = []
        for point in itertools.product(*(a.values for a in grids)):
            for sample in range(samples):
                drawn = draw(draws, self.seed, sample)
                by_key = {a.key: v for a, v in zip(grids, point, strict=True)} | drawn
                found.append(Variant(len(found), sample, {k: by_key[k] for k in self.keys}))
        return found

    def data_of(self, variant: Variant) -> dict[str, Any]:
        """The variant's mission as TOML data: the base mission with its keys set; KeyError
        names a key that names nothing."""
        data = copy.deepcopy(self.mission_data)
        for key, value in variant.parameters.items():
            set_dotted(data, key, value)
        return data

    def mission_of(self, variant: Variant) -> Mission:
        """The variant's mission, validated; MissionError names the variant and its parameters."""
        try:
            return parse_mission(self.data_of(variant), self.mission_path)
        except MissionError as err:
            raise MissionError(f"{self.path}: run {variant.index} ({variant.describe()}) of {self.mission_path}",
                               err.problems) from None
        except KeyError as err:
            raise MissionError(self.path, [(f"vary {err.args[0]}", f"run {variant.index}: no such mission key")]) \
                from None

    def check(self) -> list[Mission]:
        """Every variant's mission, validated, before anything flies."""
        return [self.mission_of(v) for v in self.variants()]


def draw(axes: list[Axis], seed: int, sample: int) -> dict[str, float]:
    """Sample ``sample``'s draws, from a generator of (seed, sample) alone."""
    rng = np.random.default_rng([seed, sample])
    out = {}
    for axis in axes:
        a, b = axis.parameters
        if axis.kind == "disc":
            # evenly over the annulus' area: the radius squared is uniform
            r = rng.uniform(a, b) if axis.spread == "radius" else math.sqrt(rng.uniform(a * a, b * b))
            bearing = rng.uniform(0.0, 2.0 * math.pi)
            out[axis.key] = axis.centre[0] + r * math.cos(bearing)
            out[axis.second_key] = axis.centre[1] + r * math.sin(bearing)
        else:
            out[axis.key] = float(rng.uniform(a, b) if axis.kind == "uniform" else rng.normal(a, b))
    return out


def set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    """Set the mission key at dotted path ``key``: tables by name, arrays of tables by the
    entry's ``name`` or its index (``vehicles.left.north_m``, ``leader.segments.0.ramp_s``).
    KeyError(key) when a step names nothing."""
    node: Any = data
    parts = key.split(".")
    for part in parts[:-1]:
        if isinstance(node, dict) and isinstance(node.get(part), (dict, list)):
            node = node[part]
        elif isinstance(node, dict) and part not in node:
            node[part] = {}  # a table the base mission leaves to its defaults ([wind], [link])
            node = node[part]
        elif isinstance(node, list):
            node = _entry(node, part, key)
        else:
            raise KeyError(key)
    if not isinstance(node, dict):
        raise KeyError(key)
    node[parts[-1]] = value


def _entry(entries: list[Any], part: str, key: str) -> Any:
    named = [e for e in entries if isinstance(e, dict) and e.get("name") == part]
    if named:
        return named[0]
    if part.isdigit() and int(part) < len(entries):
        return entries[int(part)]
    raise KeyError(key)


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file and its base mission; MissionError lists every
    problem of the file (its variants are checked by :meth:`Campaign.check`)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as err:
        raise MissionError(str(path), [("", f"cannot read: {err.strerror or err}")]) from None
    except tomllib.TOMLDecodeError as err:
        raise MissionError(str(path), [("", f"not valid TOML: {err}")]) from None
    r = Reader()
    r.unknown(data, {"campaign", "vary"}, "")
    head = r.section(data, "campaign", CAMPAIGN_KEYS, required=True)
    name = r.string(head, "name", "campaign", default=path.stem)
    mission_text = r.string(head, "mission", "campaign")
    seed = r.integer(head, "seed", "campaign", 0, 0, MAX_SEED)
    axes = _axes(r, data.get("vary", []))
    samples = r.integer(head, "samples", "campaign", 1, 1, MAX_SAMPLES)
    transport = r.string(head, "transport", "campaign", "mavlink", TRANSPORTS)
    keep_rrd = r.boolean(head, "keep_rrd", "campaign", False)
    cpus_per_run = r.number(head, "cpus_per_run", "campaign", 1.0, positive=True)
    mission_path = (path.parent / mission_text) if mission_text else path
    mission_data: dict[str, Any] = {}
    if mission_text:
        try:
            mission_data = tomllib.loads(mission_path.read_text())
        except (OSError, tomllib.TOMLDecodeError) as err:
            r.problem("campaign.mission", f"cannot read {mission_path} as TOML: {err}")
    if r.problems:
        raise MissionError(str(path), r.problems)
    return Campaign(str(path), name, str(mission_path), mission_data, seed, samples, axes, transport, keep_rrd,
                    cpus_per_run)


def _axes(r: Reader, entries: Any) -> tuple[Axis, ...]:
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        r.problem("vary", f"expected [[vary]] tables, got {type_name(entries)}")
        return ()
    axes: list[Axis] = []
    for k, entry in enumerate(entries):
        where = f"vary[{k}]"
        r.unknown(entry, VARY_KEYS, where)
        given = [name for name in ("values", *_DRAWS) if name in entry]
        if len(given) != 1:
            r.problem(where, "expected exactly one of values, uniform, normal, disc")
            continue
        keys = _disc_keys(r, entry, where) if given[0] == "disc" else (r.string(entry, "key", where),)
        if given[0] == "disc" and "key" in entry:
            r.problem(f"{where}.key", "a disc draw names its two keys in keys")
        for extra in ("keys", "centre", "spread") if given[0] != "disc" else ():
            if extra in entry:
                r.problem(f"{where}.{extra}", f"belongs to a disc draw; this entry is {given[0]}")
        for key in keys:
            if key in {k for a in axes for k in a.keys}:
                r.problem(f"{where}.key", f"{key!r} is varied twice")
        axis = _axis(r, where, keys, given[0], entry)
        if axis is not None:
            axes.append(axis)
    return tuple(axes)


def _disc_keys(r: Reader, entry: dict[str, Any], where: str) -> tuple[str, ...]:
    keys = entry.get("keys")
    if not (isinstance(keys, list) and len(keys) == 2 and all(isinstance(k, str) and k for k in keys)
            and keys[0] != keys[1]):
        r.problem(f"{where}.keys", f"expected two different mission keys for a disc draw, got {keys!r}")
        return ()
    return (keys[0], keys[1])


def _two_numbers(r: Reader, where: str, value: Any) -> tuple[float, float] | None:
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(x, (int, float)) and not
                                                                   isinstance(x, bool) and math.isfinite(x)
                                                                   for x in value)):
        r.problem(where, f"expected two finite numbers, got {value!r}")
        return None
    return float(value[0]), float(value[1])


def _axis(r: Reader, where: str, keys: tuple[str, ...], kind: str, entry: dict[str, Any]) -> Axis | None:
    value = entry[kind]
    if kind == "values":
        if not isinstance(value, list) or not value:
            r.problem(f"{where}.values", f"expected a non-empty array, got {type_name(value)}")
            return None
        return Axis(keys[0], tuple(value))
    parameters = _two_numbers(r, f"{where}.{kind}", value)
    if parameters is None or not keys:
        return None
    a, b = parameters
    why = {"uniform": "low < high", "normal": "a positive standard deviation",
           "disc": "radii 0 <= low < high"}[kind]
    if not {"uniform": a < b, "normal": b > 0, "disc": 0 <= a < b}[kind]:
        r.problem(f"{where}.{kind}", f"expected {why}, got {value!r}")
        return None
    if kind != "disc":
        return Axis(keys[0], kind=kind, parameters=parameters)
    centre = _two_numbers(r, f"{where}.centre", entry["centre"]) if "centre" in entry else (0.0, 0.0)
    spread = r.string(entry, "spread", where, "area", SPREADS)
    return Axis(keys[0], kind=kind, parameters=parameters, second_key=keys[1], centre=centre or (0.0, 0.0),
                spread=spread)
