"""Readers of a mission's ``[link]`` (every aircraft's radio: :mod:`sitl.radio.radio`) and
``[[faults]]`` (:mod:`sitl.bridge.faults`), and their checks against the fleet.
docs/links-and-faults.md describes both tables.

    [link]  loss (0..1), latency_s, jitter_s (s, >= 0), seed;
            [link.uplink], [link.downlink]: loss, latency_s, jitter_s for one direction;
            [link.vehicles.NAME]: loss, latency_s, jitter_s, and its own uplink/downlink
    [[faults]] vehicle, kind, start_s, end_s (optional), mode (mode_change only)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from contract import (
    DEFAULT_FAULT_MODE,
    DEFAULT_LINK_SEED,
    FAULT_MODES,
    Direction,
    Fault,
    FaultKind,
    LinkLayer,
    LinkModel,
    LinkSettings,
    fault_problems,
    parse_fault,
    parse_link_text,
    parse_mute,
)
from guidance.mission.reader import Reader, join, type_name
from guidance.mission.schema import FAULT_KEYS, LINK_DIRECTION_KEYS, LINK_KEYS, LINK_VEHICLE_KEYS

#: Largest link seed (it seeds Python's generator through a string: any size would do).
MAX_LINK_SEED = 2**63 - 1


def _settings(r: Reader, table: dict, path: str) -> LinkSettings:
    """loss, latency_s and jitter_s of one table; a wrong value is reported and left unset."""
    loss = r.number(table, "loss", path, default=math.nan) if "loss" in table else None
    if loss is not None and math.isfinite(loss) and not 0 <= loss <= 1:
        r.problem(join(path, "loss"), f"expected a probability in [0, 1], got {loss:g}")
        loss = None
    values: dict[str, float | None] = {"loss": loss}
    for key in ("latency_s", "jitter_s"):
        values[key] = r.number(table, key, path, default=math.nan, non_negative=True) if key in table else None
    cleaned = {k: (v if v is not None and math.isfinite(v) and v >= 0 else None) for k, v in values.items()}
    return LinkSettings(**cleaned)


def _layer(r: Reader, table: dict, path: str) -> LinkLayer:
    """A table's own settings and its [uplink] and [downlink] sub-tables."""
    directions = {}
    for direction in Direction:
        sub = r.table(table, direction.value, path)
        sub_path = join(path, direction.value)
        r.unknown(sub, LINK_DIRECTION_KEYS, sub_path)
        directions[direction.value] = _settings(r, sub, sub_path)
    return LinkLayer(_settings(r, table, path), **directions)


def read_link(r: Reader, data: dict) -> LinkModel:
    """[link]; a perfect link when it is missing. Vehicle names are checked by :func:`check_link`."""
    t = r.section(data, "link", LINK_KEYS)
    seed = r.integer(t, "seed", "link", default=DEFAULT_LINK_SEED, low=0, high=MAX_LINK_SEED)
    vehicles_table = r.table(t, "vehicles", "link")
    vehicles = []
    for name, table in vehicles_table.items():
        path = f"link.vehicles.{name}"
        if not isinstance(table, dict):
            r.problem(path, f"expected a table, got {type_name(table)}")
            continue
        r.unknown(table, LINK_VEHICLE_KEYS, path)
        vehicles.append((name, _layer(r, table, path)))
    return LinkModel(_layer(r, t, "link"), tuple(vehicles), seed)


def read_faults(r: Reader, data: dict) -> tuple[Fault, ...]:
    """Every [[faults]] entry; none when any is wrong (each is reported), so that a fault's
    index stays its index in the file. Checked against the fleet by :func:`check_faults`."""
    raw = data.get("faults", [])
    if not isinstance(raw, list) or not all(isinstance(x, dict) for x in raw):
        r.problem("faults", "expected [[faults]] tables")
        return ()
    faults = [_read_fault(r, f, f"faults[{k}]") for k, f in enumerate(raw)]
    read = tuple(f for f in faults if f is not None)
    return read if len(read) == len(faults) else ()


def _read_fault(r: Reader, f: dict, path: str) -> Fault | None:
    before = len(r.problems)
    r.unknown(f, FAULT_KEYS, path)
    vehicle = r.string(f, "vehicle", path)
    kind = r.string(f, "kind", path, choices=[k.value for k in FaultKind])
    start_s = r.number(f, "start_s", path, non_negative=True)
    end_s = r.number(f, "end_s", path, default=math.nan) if "end_s" in f else None
    if end_s is not None and math.isfinite(start_s) and math.isfinite(end_s) and end_s <= start_s:
        r.problem(join(path, "end_s"), f"expected an end after start_s ({start_s:g}), got {end_s:g}")
    mode = None
    if "mode" in f:
        if kind != FaultKind.MODE_CHANGE.value:
            r.problem(join(path, "mode"), f"only a mode_change fault takes a mode, not {kind or 'this kind'}")
        mode = r.string(f, "mode", path, default=DEFAULT_FAULT_MODE, choices=FAULT_MODES)
    if len(r.problems) > before:
        return None
    return Fault(vehicle, FaultKind(kind), start_s, end_s, mode)


def check_link(r: Reader, link: LinkModel, flown: Sequence[str]) -> None:
    """Every [link.vehicles.NAME] names a flown vehicle (a virtual leader has no radio)."""
    for name, _ in link.vehicles:
        if name not in flown:
            r.problem(f"link.vehicles.{name}", f"expected a flown vehicle ({', '.join(flown)}), got {name!r}")


def check_faults(r: Reader, faults: Sequence[Fault], flown: Sequence[str], duration_s: float) -> None:
    """Each fault hits a flown vehicle within the run, one of a kind at a time per vehicle."""
    for k, key, why in fault_problems(faults, flown, duration_s):
        r.problem(f"faults[{k}].{key}", why)


def with_command_line(
    link: LinkModel, faults: Sequence[Fault], flown: Sequence[str], duration_s: float,
    link_text: str | None = None, fault_texts: Sequence[str] = (), mute_texts: Sequence[str] = (),
) -> tuple[LinkModel, tuple[Fault, ...]]:
    """A mission's link and faults with ``--link`` over the base values and ``--fault`` and
    ``--mute`` added; ValueError with a one-line message naming the option at fault."""
    if link_text is not None:
        try:
            link = link.with_base(*parse_link_text(link_text))
        except ValueError as error:
            raise ValueError(f"--link: {error}") from None
    added: list[tuple[str, Fault]] = []
    for option, texts, parse in (("--fault", fault_texts, parse_fault), ("--mute", mute_texts, parse_mute)):
        for text in texts:
            try:
                added.append((f"{option} {text}", parse(text)))
            except ValueError as error:
                raise ValueError(f"{option}: {error}") from None
    every = (*faults, *(f for _, f in added))
    for k, key, why in fault_problems(every, flown, duration_s):
        where = f"faults[{k}]" if k < len(faults) else added[k - len(faults)][0]
        raise ValueError(f"{where}: {key}: {why}")
    return link, every
