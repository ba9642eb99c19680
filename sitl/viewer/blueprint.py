"""How a recording looks: the timeline, colours and marker sizes, the static styling of
every entity, the mission's text panel and the default blueprint (the layout a viewer
opens with). Takes rerun-sdk from :mod:`sitl.viewer.sdk`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

from guidance.mission import Mission
from sitl.viewer.sdk import load_blueprint, load_rerun

#: The timeline every row is on, in seconds of simulation time.
TIMELINE = "sim_time"

RGB = tuple[int, int, int]
RGBA = tuple[int, int, int, int]

# One colour per flown vehicle, a grey for a virtual root.
PALETTE: tuple[RGB, ...] = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207), (127, 127, 127),
)
VIRTUAL_RGB: RGB = (150, 150, 150)
STALL_RGB: RGB = (200, 30, 30)
EDGE_RGBA: RGBA = (180, 180, 180, 150)


def rgba(rgb: RGB, alpha: int = 255) -> RGBA:
    """``rgb`` with an alpha (0-255)."""
    return (*rgb, alpha)


def lighter(rgb: RGB, amount: float = 0.5) -> RGB:
    """``rgb`` moved ``amount`` (0-1) of the way to white."""
    r, g, b = (int(c + (255 - c) * amount) for c in rgb)
    return (r, g, b)


def member_colors(mission: Mission) -> dict[str, RGB]:
    """A colour per flown vehicle in mission order (the palette repeats), grey for a virtual root."""
    colors = {v.name: PALETTE[k % len(PALETTE)] for k, v in enumerate(mission.vehicles)}
    if mission.virtual_root is not None:
        colors[mission.tree.root.name] = VIRTUAL_RGB
    return colors


def length_scale_m(mission: Mission) -> float:
    """A length that sizes markers, m: the largest follower offset, else 10 s of the root's speed."""
    offsets = [math.hypot(m.offset.forward_m, m.offset.right_m) for m in mission.tree.followers if m.offset]
    if offsets and max(offsets) > 0:
        return max(offsets)
    speed_mps = max(s.airspeed_mps for s in mission.formation.profile.segments)
    return max(10.0 * speed_mps, 1e-3)


class SeriesStyle(NamedTuple):
    """One line of a time-series view: its legend label, colour and width (UI points)."""

    label: str
    rgb: RGB
    width: float


def series_styles(name: str, rgb: RGB, follower: bool) -> dict[str, SeriesStyle]:
    """The style of each series of vehicle ``name``, by path under ``vehicles/NAME/``;
    a follower also has its target distance and relative position."""
    light = lighter(rgb)
    styles = {
        "airspeed_mps/truth": SeriesStyle(f"{name} truth", rgb, 2.0),
        "airspeed_mps/command": SeriesStyle(f"{name} command", light, 1.0),
        "airspeed_mps/flown": SeriesStyle(f"{name} flown (clamped)", light, 1.0),
        "airspeed_mps/stall": SeriesStyle(f"{name} stall", STALL_RGB, 1.0),
        "stall_margin_mps": SeriesStyle(f"{name} above stall", rgb, 2.0),
        "turn_rate_rps/truth": SeriesStyle(f"{name} truth", rgb, 2.0),
        "turn_rate_rps/command": SeriesStyle(f"{name} command", light, 1.0),
        "turn_rate_rps/flown": SeriesStyle(f"{name} flown (clamped)", light, 1.0),
        "altitude_m/truth": SeriesStyle(f"{name} truth", rgb, 2.0),
        "altitude_m/command": SeriesStyle(f"{name} command", light, 1.0),
        "wind_mps/north": SeriesStyle(f"{name} wind north", rgb, 1.5),
        "wind_mps/east": SeriesStyle(f"{name} wind east", lighter(rgb, 0.35), 1.5),
    }
    if follower:
        styles.update({
            "target_distance_m": SeriesStyle(f"{name} to target", rgb, 2.0),
            "relative_position_m/forward": SeriesStyle(f"{name} forward", rgb, 2.0),
            "relative_position_m/right": SeriesStyle(f"{name} right", lighter(rgb, 0.35), 2.0),
            "relative_position_m/forward_goal": SeriesStyle(f"{name} forward goal", rgb, 0.75),
            "relative_position_m/right_goal": SeriesStyle(f"{name} right goal", lighter(rgb, 0.35), 0.75),
        })
    return styles


def log_static(rec: Any, mission: Mission, colors: dict[str, RGB]) -> None:
    """Log what never changes: the 3-D frame, the mission text, and the colour, label and
    size of every marker and series (``colors`` by member name, a virtual root too)."""
    rr = load_rerun()
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)  # x east, y north, z up
    rec.log("mission", rr.TextDocument(mission_markdown(mission), media_type="text/markdown"), static=True)
    virtual = mission.tree.root.name if mission.virtual_root is not None else None
    for name in [v.name for v in mission.vehicles] + ([virtual] if virtual else []):
        _log_member_markers(rec, name, colors[name], f"{name} (virtual)" if name == virtual else name)
    for member in mission.tree.followers:
        _log_target_markers(rec, member.name, colors[member.name])
    for space, strips in (("map", rr.LineStrips2D), ("world", rr.LineStrips3D)):
        rec.log(f"{space}/edges", strips.from_fields(colors=[rgba(EDGE_RGBA[:3], EDGE_RGBA[3])], radii=[-0.75]),
                static=True)
    for spec in mission.vehicles:
        follower = mission.tree.member(spec.name).parent is not None
        for path, style in series_styles(spec.name, colors[spec.name], follower).items():
            rec.log(f"vehicles/{spec.name}/{path}",
                    rr.SeriesLines(names=style.label, colors=[style.rgb], widths=[style.width]), static=True)


def _log_member_markers(rec: Any, name: str, rgb: RGB, label: str) -> None:
    """A member's heading arrow and trail, on the map and in 3-D (negative radii are UI points)."""
    rr = load_rerun()
    for space, arrows in (("map", rr.Arrows2D), ("world", rr.Arrows3D)):
        rec.log(f"{space}/{name}/pose", arrows.from_fields(colors=[rgba(rgb)], labels=[label],
                                                         show_labels=True, radii=[-2.0]), static=True)
        strips = rr.LineStrips2D if space == "map" else rr.LineStrips3D
        rec.log(f"{space}/{name}/trail", strips.from_fields(colors=[rgba(rgb, 170)], radii=[-1.0]), static=True)


def _log_target_markers(rec: Any, name: str, rgb: RGB) -> None:
    """A follower's target: a faint arrow on the map, a faint point in 3-D."""
    rr = load_rerun()
    rec.log(f"map/{name}/target", rr.Arrows2D.from_fields(
        colors=[rgba(rgb, 90)], labels=[f"{name} target"], show_labels=False, radii=[-1.5]), static=True)
    rec.log(f"world/{name}/target", rr.Points3D.from_fields(colors=[rgba(rgb, 90)], radii=[-4.0]), static=True)


def mission_markdown(mission: Mission) -> str:
    """A short description of the mission for the viewer's text panel."""
    lines = [f"# {mission.name}", "", mission.description or "", "",
             f"{mission.classification.kind.value}: {mission.classification.reason}", "",
             "| vehicle | aircraft | parent | offset forward, right (m) |", "| --- | --- | --- | --- |"]
    kinds = {v.name: v.aircraft for v in mission.vehicles}
    for member in mission.tree.members:
        offset = "-" if member.offset is None else f"{member.offset.forward_m:g}, {member.offset.right_m:g}"
        lines.append(f"| {member.name} | {kinds.get(member.name, 'virtual')} | {member.parent or '-'} | {offset} |")
    return "\n".join(lines) + "\n"


def default_blueprint(mission: Mission) -> Any:
    """The layout a viewer opens with: the top-down formation and the airspeeds first."""
    rrb = load_blueprint()
    names = [v.name for v in mission.vehicles]
    followers = [m.name for m in mission.tree.followers if m.name in names]

    whole_run = rrb.TimeAxis(  # the whole run, not a window around the time cursor
        view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite()),
    )

    def series(title: str, paths: Sequence[str]) -> Any:
        contents = [f"+ /vehicles/{p}/**" for p in paths]
        contents += [f"- /vehicles/{p}/flown" for p in paths]  # equal to the command unless clamped
        return rrb.TimeSeriesView(origin="/vehicles", contents=contents, name=title, axis_x=whole_run)

    def per_vehicle(metric: str, who: Sequence[str]) -> list[str]:
        return [f"{name}/{metric}" for name in who]

    formation = rrb.Spatial2DView(origin="/map", name="formation, top-down (north up, east right)")
    airspeed = series("airspeed (m/s): truth, command, stall", per_vehicle("airspeed_mps", names))
    more = rrb.Tabs(
        series("turn rate (rad/s)", per_vehicle("turn_rate_rps", names)),
        series("distance to target (m)", per_vehicle("target_distance_m", followers)),
        series("position relative to parent (m, parent's body frame)", per_vehicle("relative_position_m", followers)),
        series("altitude (m)", per_vehicle("altitude_m", names)),
        series("airspeed above stall (m/s)", per_vehicle("stall_margin_mps", names)),
        series("wind at the aircraft (m/s, toward north, east)", per_vehicle("wind_mps", names)),
    )
    below = rrb.Tabs(
        rrb.TextLogView(origin="/events", name="events"),
        rrb.Spatial3DView(origin="/world", name="formation, 3-D (up = altitude)"),
        rrb.TextDocumentView(origin="/mission", name="mission"),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(formation, below, row_shares=[3, 1]),
            rrb.Vertical(airspeed, more, row_shares=[1, 1]),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE),
        collapse_panels=False,
    )
