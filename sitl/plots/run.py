"""``formation plot RUN_DIR``: static PNG figures of a run, like the paper's (Sec. V).

Reads what ``formation run`` leaves in a run folder: truth.npz (the simulator's truth),
mission.toml (the mission, copied there by the run), summary.json and, when present,
guidance.npz (the commands guidance computed). Targets and relative positions come from
:mod:`sitl.records.tracks`, as summary.json's do, so the figures agree with it: each
member's heading is its air-relative track angle; the darts drawn for the aircraft
point along their noses (the yaw). Needs matplotlib (the ``plot`` extra,
:mod:`sitl.plots.figures`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from guidance.mission import Mission, MissionError
from sitl.mission import load_mission
from sitl.plots.figures import PlotError, pyplot
from sitl.records import Track, Truth, load_truth, member_tracks, relative_positions, target_distances

#: The figures written, by file name.
FIGURES = (
    "trajectories.png",
    "relative_positions.png",
    "headings.png",
    "airspeeds.png",
    "turn_rates.png",
    "target_distances.png",
)
#: Formation snapshots drawn on the trajectories.
SNAPSHOTS = 5
_DPI = 120
_VIRTUAL_COLOR = "0.55"


def _load_run(run_dir: Path) -> tuple[Mission, Truth, dict, dict | None]:
    if not run_dir.is_dir():
        raise PlotError(f"{run_dir} is not a folder")
    if not (run_dir / "truth.npz").exists():
        raise PlotError(f"{run_dir} has no truth.npz: is it a folder written by formation run?")
    summary_path = run_dir / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    candidates = [run_dir / "mission.toml"]
    if summary.get("mission_file"):
        candidates.append(Path(summary["mission_file"]))
    mission_path = next((p for p in candidates if p.is_file()), None)
    if mission_path is None:
        raise PlotError(f"{run_dir} has no mission.toml and its summary names no mission file that exists")
    try:
        mission = load_mission(mission_path)
    except MissionError as err:
        raise PlotError(f"cannot load the run's mission: {err}") from None
    truth = load_truth(run_dir / "truth.npz")
    missing = [v.name for v in mission.vehicles if v.name not in truth.names]
    if missing:
        raise PlotError(f"{mission_path} names vehicles the run's truth.npz lacks: {', '.join(missing)}")
    guidance = None
    if (run_dir / "guidance.npz").exists():
        with np.load(run_dir / "guidance.npz") as g:
            guidance = {key: g[key].copy() for key in g.files}
    return mission, truth, summary, guidance


def plot_run(run_dir: Path, out_dir: Path | None = None) -> list[Path]:
    """Write :data:`FIGURES` for the run in ``run_dir`` into ``out_dir`` (default
    ``run_dir/figures``); returns the files written."""
    run_dir = Path(run_dir)
    mission, truth, summary, guidance = _load_run(run_dir)
    plt = pyplot()
    out_dir = Path(out_dir) if out_dir is not None else run_dir / "figures"
    out_dir.mkdir(parents=True, exist_ok=True)
    tracks = member_tracks(mission, truth)
    colors = _colors(mission, plt)
    title = f"{mission.name} ({summary.get('formation_type', mission.classification.kind.value)})"
    time_s = truth.time_s

    def single(draw: Any, *args: Any) -> Any:
        fig, ax = plt.subplots(figsize=(8, 6))
        draw(ax, mission, *args, colors)
        return fig

    makers = {
        "trajectories.png": lambda: single(_trajectories, tracks, time_s),
        "relative_positions.png": lambda: _relative_positions(plt, mission, tracks, time_s, colors),
        "headings.png": lambda: single(_headings, tracks, time_s),
        "airspeeds.png": lambda: single(_airspeeds, truth, guidance),
        "turn_rates.png": lambda: single(_turn_rates, truth, guidance),
        "target_distances.png": lambda: single(_target_distances, tracks, time_s),
    }
    written = []
    for name in FIGURES:
        fig = makers[name]()
        fig.suptitle(title)
        fig.tight_layout()
        path = out_dir / name
        fig.savefig(path, dpi=_DPI)
        plt.close(fig)
        written.append(path)
    return written


def _colors(mission: Mission, plt: Any) -> dict[str, Any]:
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colors = {v.name: cycle[k % len(cycle)] for k, v in enumerate(mission.vehicles)}
    if mission.virtual_root is not None:
        colors[mission.tree.root.name] = _VIRTUAL_COLOR
    return colors


def _label(mission: Mission, name: str) -> str:
    return f"{name} (virtual)" if mission.virtual_root is not None and name == mission.tree.root.name else name


def _dart(heading_rad: float) -> np.ndarray:
    """Vertices of an arrow-head marker pointing along ``heading_rad`` in an (east, north) plot."""
    shape = np.array([[0.0, 1.0], [-0.6, -0.8], [0.0, -0.4], [0.6, -0.8], [0.0, 1.0]])
    a = -heading_rad  # heading turns clockwise from north in the (east, north) plane
    rotation = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return shape @ rotation.T


def _snapshot_rows(time_s: np.ndarray) -> list[int]:
    return sorted(set(np.linspace(0, len(time_s) - 1, SNAPSHOTS).round().astype(int).tolist()))


def _finish_axes(ax: Any, xlabel: str, ylabel: str, title: str) -> None:
    """Axis labels, title, a light grid and the legend, alike on every figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def _trajectories(ax: Any, mission: Mission, tracks: dict[str, Track], time_s: np.ndarray, colors: dict) -> None:
    """Paths in the plane (east right, north up) with the formation drawn at a few instants."""
    for name in mission.tree.names:
        track = tracks[name]
        style = "--" if colors[name] == _VIRTUAL_COLOR else "-"
        ax.plot(track.east_m, track.north_m, style, color=colors[name], lw=1.0, label=_label(mission, name))
    root = mission.tree.root.name
    for row in _snapshot_rows(time_s):
        for link in mission.tree.links:
            p, c = tracks[link.parent], tracks[link.name]
            ax.plot([p.east_m[row], c.east_m[row]], [p.north_m[row], c.north_m[row]], "-", color="0.2", lw=0.8)
        for name in mission.tree.names:
            track = tracks[name]
            ax.plot(track.east_m[row], track.north_m[row], linestyle="none", marker=_dart(track.nose_rad[row]),
                    markersize=11, color=colors[name], markeredgecolor="black", markeredgewidth=0.5)
        ax.annotate(f"t = {time_s[row]:.0f} s", (tracks[root].east_m[row], tracks[root].north_m[row]),
                    textcoords="offset points", xytext=(8, 8), fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    _finish_axes(ax, "east (m)", "north (m)",
                 "trajectories, with the formation at a few instants (tree edges in black)")


def _relative_positions(plt: Any, mission: Mission, tracks: dict[str, Track], time_s: np.ndarray, colors: dict) -> Any:
    """Each follower's position in its parent's body frame (forward, right) and its goal."""
    followers = mission.tree.links
    fig, axes = plt.subplots(max(1, len(followers)), 1, figsize=(8, max(3.0, 2.2 * len(followers)) + 1),
                             sharex=True, squeeze=False)
    for ax, member in zip(axes[:, 0], followers, strict=False):  # one empty axes when there is no follower
        rel = relative_positions(tracks[member.parent], tracks[member.name])
        color = colors[member.name]
        ax.plot(time_s, rel[:, 0], color=color, lw=1.2, label="forward")
        ax.plot(time_s, rel[:, 1], color=color, lw=1.2, ls="-.", label="right")
        ax.axhline(member.offset.forward_m, color="0.3", lw=0.8, ls="--", label="goal")
        ax.axhline(member.offset.right_m, color="0.3", lw=0.8, ls="--")
        ax.set_ylabel(f"{member.name} from {member.parent} (m)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    if not followers:
        axes[0, 0].text(0.5, 0.5, "no followers", ha="center", va="center", transform=axes[0, 0].transAxes)
    axes[-1, 0].set_xlabel("sim time (s)")
    axes[0, 0].set_title("relative positions in the parent's body frame (forward, right)")
    return fig


def _headings(ax: Any, mission: Mission, tracks: dict[str, Track], time_s: np.ndarray, colors: dict) -> None:
    """The unicycle headings (air-relative track angles) and, thin, the aircraft's yaws."""
    for name in mission.tree.names:
        track = tracks[name]
        ax.plot(time_s, np.unwrap(track.heading_rad), color=colors[name], lw=1.2, label=_label(mission, name))
        if track.yaw_rad is not None:
            ax.plot(time_s, np.unwrap(track.yaw_rad), color=colors[name], lw=0.7, ls=":", label=f"{name} yaw")
    _finish_axes(ax, "sim time (s)", "heading, unwrapped (rad)",
                 "air-relative track angles (dotted: yaw), from north toward east")


def _commanded(guidance: dict | None, key: str, name: str) -> tuple[np.ndarray, np.ndarray] | None:
    """(time_s, values) of a guidance.npz column, where guidance computed one."""
    if guidance is None or name not in list(guidance["names"]):
        return None
    column = guidance[key][:, list(guidance["names"]).index(name)]
    mask = np.isfinite(column)
    return (guidance["time_s"][mask], column[mask]) if mask.any() else None


def _airspeeds(ax: Any, mission: Mission, truth: Truth, guidance: dict | None, colors: dict) -> None:
    stalls: dict[float, list[str]] = {}
    for spec in mission.vehicles:
        n, color = truth.vehicle(spec.name), colors[spec.name]
        ax.plot(truth.time_s, truth.airspeed_mps[:, n], color=color, lw=1.4, label=f"{spec.name}")
        asked = _commanded(guidance, "commanded_airspeed_mps", spec.name)
        if asked is not None:
            ax.plot(*asked, color=color, lw=0.7, alpha=0.6, label=f"{spec.name} command")
        if spec.envelope.stall_airspeed_mps > 0:
            stalls.setdefault(spec.envelope.stall_airspeed_mps, []).append(spec.name)
    for stall_mps, names in stalls.items():
        ax.axhline(stall_mps, color="tab:red", lw=1.0, ls="--", label=f"stall ({', '.join(names)})")
    _finish_axes(ax, "sim time (s)", "true airspeed (m/s)", "airspeeds (truth; thin: commanded) and stall speeds")


def _turn_rates(ax: Any, mission: Mission, truth: Truth, guidance: dict | None, colors: dict) -> None:
    for spec in mission.vehicles:
        n, color = truth.vehicle(spec.name), colors[spec.name]
        ax.plot(truth.time_s, truth.turn_rate_rps[:, n], color=color, lw=1.4, label=spec.name)
        asked = _commanded(guidance, "commanded_turn_rate_rps", spec.name)
        if asked is not None:
            ax.plot(*asked, color=color, lw=0.7, alpha=0.6, label=f"{spec.name} command")
    _finish_axes(ax, "sim time (s)", "turn rate (rad/s, right positive)", "turn rates (truth; thin: commanded)")


def _target_distances(ax: Any, mission: Mission, tracks: dict[str, Track], time_s: np.ndarray, colors: dict) -> None:
    """Distance of each follower to its adjoint-orbit target, log scale, with the tolerance."""
    for member in mission.tree.links:
        distance = target_distances(tracks[member.parent], tracks[member.name], member.offset.forward_m,
                                    member.offset.right_m)
        ax.semilogy(time_s, np.maximum(distance, 1e-12), color=colors[member.name], lw=1.2, label=member.name)
    ax.axhline(mission.tolerance_m, color="0.3", lw=0.8, ls="--", label=f"tolerance {mission.tolerance_m:g} m")
    ax.set_xlabel("sim time (s)")
    ax.set_ylabel("distance to target (m)")
    ax.set_title("formation error: distance to the adjoint-orbit target")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", fontsize=8)
