"""``formation plot CAMPAIGN_DIR``: PNG figures of a campaign's results.csv.

Each outcome against each varied parameter (one figure per outcome, a panel per parameter)
and success maps over pairs of parameters, every run told apart by what became of it:
passed every check, flew and failed a check, or could not fly (docs/campaigns.md). The
varied parameters are the columns between ``seed`` and ``status``. The table is read with
the csv module, so no pyarrow is needed; matplotlib (the ``plot`` extra) is imported
with the Agg backend, by :mod:`sitl.plots.figures`.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

from sitl.campaign import CAMPAIGN_RECORD, RESULTS_CSV
from sitl.plots.figures import PlotError, pyplot
from sitl.plots.run import plot_run

#: The outcomes drawn, by column, with their axis labels. The wall time and real-time
#: factor are left out: they measure the machine's load, not the parameters' effect.
OUTCOMES = {
    "worst_settled_error_m": "worst settled formation error (m)",
    "worst_final_error_m": "worst final formation error (m)",
    "worst_convergence_time_s": "worst convergence time (s)",
    "min_stall_margin_mps": "least airspeed above stall (m/s)",
    "min_separation_m": "least separation (m)",
    "setpoints_rejected": "setpoints rejected (count)",
}
#: What became of a run: its name, legend label, colour and marker.
CLASSES = {
    "passed": ("passed every check", "tab:green", "o"),
    "check_failed": ("flew, failed a check", "tab:orange", "s"),
    "not_flown": ("could not fly", "tab:red", "X"),
}
#: A parameter with at most this many distinct values, some repeated, is a grid: its points
#: are spread across a strip around each value so that none hides another.
GRID_LEVELS = 12
#: Pairs of the first this many varied keys get a success map by default.
MAP_KEYS = 3
#: A positive outcome whose largest value is this many times its smallest is drawn on a log axis.
LOG_SPAN = 100.0
_UNITS = {"_mps": "m/s", "_rps": "rad/s", "_deg": "deg", "_rad": "rad", "_hz": "Hz", "_m": "m", "_s": "s"}
_REQUIRED = ("run", "sample", "seed", "status", "ok", *OUTCOMES)
_DPI = 120


@dataclass(frozen=True)
class Parameter:
    """A varied key's value in each row: numbers, or text ``levels`` (booleans, strings,
    mixed grids) drawn on a categorical axis in the order first met. drawn: a random key
    (one value per sample, docs/campaigns.md), not a grid."""

    key: str
    cells: tuple[float | str, ...]
    levels: tuple[str, ...] | None = None
    drawn: bool = False

    def positions(self) -> np.ndarray:
        """Each row's place on the axis: the number, or the index of its level."""
        if self.levels is None:
            return np.array(self.cells, dtype=float)
        return np.array([self.levels.index(str(c)) for c in self.cells], dtype=float)

    def label(self) -> str:
        """The dotted key with the unit its name carries (``gains.k1_mps (m/s)``)."""
        unit = next((u for suffix, u in _UNITS.items() if self.key.endswith(suffix)), None)
        return f"{self.key} ({unit})" if unit else self.key

    def grid(self) -> bool:
        """Few distinct values, some repeated: points would stack on one another."""
        distinct = len(set(self.cells))
        return self.levels is not None or (not self.drawn and distinct <= GRID_LEVELS and distinct < len(self.cells))


@dataclass(frozen=True)
class Results:
    """A campaign's rows as read from ``path``: each run's index and class (a key of
    :data:`CLASSES`), the varied parameters, and each outcome's values (None: no value)."""

    path: Path
    runs: tuple[int, ...]
    classes: tuple[str, ...]
    parameters: tuple[Parameter, ...]
    outcomes: dict[str, tuple[float | None, ...]]

    @property
    def name(self) -> str:
        """The campaign's name, from the folder's campaign.json when it has one, else the
        folder's name."""
        try:
            return str(json.loads((self.path.parent / CAMPAIGN_RECORD).read_text())["name"])
        except (OSError, ValueError, KeyError, TypeError):
            return self.path.parent.name

    def __post_init__(self) -> None:
        sizes = {len(self.classes), *(len(p.cells) for p in self.parameters), *map(len, self.outcomes.values())}
        if sizes != {len(self.runs)} or not self.runs:
            raise ValueError("every column needs one value per run, and at least one run")

    def parameter(self, key: str) -> Parameter:
        """The varied parameter ``key``; PlotError naming the varied keys when there is none."""
        found = next((p for p in self.parameters if p.key == key), None)
        if found is None:
            keys = ", ".join(p.key for p in self.parameters) or "none"
            raise PlotError(f"{self.path} varies no key {key!r}; its varied keys: {keys}")
        return found


def read_results(campaign_dir: Path) -> Results:
    """Read ``campaign_dir/results.csv`` as formation campaign writes it; PlotError naming
    the file and what was expected when it cannot be plotted."""
    path = Path(campaign_dir) / RESULTS_CSV
    if not Path(campaign_dir).is_dir():
        raise PlotError(f"{campaign_dir} is not a folder")
    if not path.is_file():
        raise PlotError(f"{campaign_dir} has no {RESULTS_CSV}: is it a folder written by formation campaign?")
    with path.open(newline="") as file:
        reader = csv.DictReader(file)
        names = list(reader.fieldnames or [])
        rows = list(reader)
    if not names:
        raise PlotError(f"{path} is empty: expected a header row and one row per run")
    missing = [n for n in _REQUIRED if n not in names]
    if missing:
        raise PlotError(f"{path} lacks the column(s) {', '.join(missing)}: expected the columns formation "
                        "campaign writes (docs/campaigns.md)")
    if names.index("seed") > names.index("status"):
        raise PlotError(f"{path}: expected the varied keys between the seed and status columns")
    if not rows:
        raise PlotError(f"{path} has no runs: only its header")
    for line, row in enumerate(rows, start=2):
        if None in row or None in row.values():
            raise PlotError(f"{path} line {line}: expected {len(names)} cells, as in its header")
    keys = names[names.index("seed") + 1:names.index("status")]
    runs = tuple(int(_number(path, row, "run", required=True) or 0) for row in rows)
    return Results(path, runs, tuple(_class(path, row) for row in rows),
                   tuple(_parameter(key, [row[key] for row in rows], [row["sample"] for row in rows]) for key in keys),
                   {name: tuple(_number(path, row, name) for row in rows) for name in OUTCOMES})


def _number(path: Path, row: dict[str, str], name: str, required: bool = False) -> float | None:
    """A cell as a number; None when empty or NaN (no value) unless one is required."""
    cell = row[name].strip()
    try:
        value = float(cell) if cell else math.nan
    except ValueError:
        value = None
    if value is None or (required and not math.isfinite(value)):
        expected = "a number" if required else "a number or nothing"
        raise PlotError(f"{path}: run {row.get('run', '?')}, column {name}: expected {expected}, got {cell!r}")
    return None if math.isnan(value) else value


def _class(path: Path, row: dict[str, str]) -> str:
    status, ok = row["status"].strip(), row["ok"].strip()
    if status == "failed":
        return "not_flown"
    if status != "flown" or ok not in ("True", "False"):
        raise PlotError(f"{path}: run {row['run']}: expected status flown with ok True or False, or status "
                        f"failed; got status {status!r}, ok {ok!r}")
    return "passed" if ok == "True" else "check_failed"


def _parameter(key: str, cells: list[str], samples: list[str]) -> Parameter:
    """Numbers when every cell is a finite number, else text levels (False before True).
    A key with one value per sample, differing between samples, is a random draw."""
    try:
        numbers = [float(c) for c in cells]
    except ValueError:
        numbers = []
    if numbers and all(math.isfinite(x) for x in numbers):
        per_sample = set(zip(samples, numbers, strict=True))
        drawn = len(per_sample) == len(set(samples)) and len(set(numbers)) > 1
        return Parameter(key, tuple(numbers), drawn=drawn)
    levels = list(dict.fromkeys(cells))
    if set(levels) <= {"False", "True"}:
        levels.sort()
    return Parameter(key, tuple(cells), tuple(levels))


def spread(base: np.ndarray, groups: Sequence[Any], width: float) -> np.ndarray:
    """``base`` with the members of each group of equal keys spread evenly over
    ``base +- width / 2``, in row order, so that stacked points stand side by side."""
    out = np.array(base, dtype=float)
    members: dict[Any, list[int]] = {}
    for row, group in enumerate(groups):
        members.setdefault(group, []).append(row)
    for rows in members.values():
        if len(rows) > 1:
            out[rows] += np.linspace(-width / 2, width / 2, len(rows))
    return out


def _strip_width(parameter: Parameter) -> float:
    """The strip a grid value's points share: 0.4 of the gap between neighbouring values.
    A random key's points, shared by every grid point, move apart by 1 % of its span only."""
    values = np.unique(parameter.positions())
    if parameter.drawn:
        return 0.01 * float(values[-1] - values[0])
    gaps = np.diff(values)
    return 0.4 * float(gaps.min()) if gaps.size else 0.1 * max(abs(float(values[0])), 1.0)


def _axis_places(parameter: Parameter, groups: Sequence[Any]) -> np.ndarray:
    base = parameter.positions()
    return spread(base, groups, _strip_width(parameter)) if parameter.grid() or parameter.drawn else base


def _set_axis(ax: Any, parameter: Parameter, axis: str) -> None:
    (ax.set_xlabel if axis == "x" else ax.set_ylabel)(parameter.label())
    if parameter.levels is not None:
        ticks, names = list(range(len(parameter.levels))), list(parameter.levels)
    elif parameter.grid():  # a tick at each grid value, so each strip reads as one value
        ticks = sorted(set(parameter.positions().tolist()))
        names = [f"{t:g}" for t in ticks]
    else:
        return
    (ax.set_xticks if axis == "x" else ax.set_yticks)(ticks, names)
    if parameter.levels is not None:  # half a step beyond the first and last level
        (ax.set_xlim if axis == "x" else ax.set_ylim)(-0.5, len(parameter.levels) - 0.5)


def _outcome_panel(ax: Any, results: Results, parameter: Parameter, outcome: str) -> None:
    """One outcome against one parameter, each class apart; runs without a value on the top edge."""
    x = _axis_places(parameter, parameter.cells)
    values = results.outcomes[outcome]
    known = np.array([v is not None for v in values])
    y = np.array([math.nan if v is None else v for v in values])
    for name, (label, color, marker) in CLASSES.items():
        mine = np.array([c == name for c in results.classes])
        shown, absent = mine & known, mine & ~known
        if shown.any():
            ax.scatter(x[shown], y[shown], c=color, marker=marker, s=28, alpha=0.8, gid=name,
                       label=f"{label} ({int(shown.sum())})", zorder=3)
        if absent.any():
            # x in data, y in axes units: on the top edge whatever the outcome's scale
            ax.scatter(x[absent], np.ones(int(absent.sum())), transform=ax.get_xaxis_transform(), clip_on=False,
                       facecolors="none", edgecolors=color, marker=marker, s=40, gid=f"{name}:no_value",
                       label=f"{label}: no value, on the top edge ({int(absent.sum())})", zorder=3)
            ax.dataLim.update_from_data_x(x[absent], ignore=False)  # not counted by autoscaling otherwise
    ax.autoscale_view()
    positive = y[known & (y > 0)]
    if positive.size == known.sum() > 1 and positive.max() >= LOG_SPAN * positive.min():
        ax.set_yscale("log")
    if not known.any():
        ax.text(0.5, 0.5, "no run has a value", ha="center", va="center", transform=ax.transAxes)
    _set_axis(ax, parameter, "x")
    ax.set_ylabel(OUTCOMES[outcome])
    ax.grid(True, which="both", alpha=0.3)


def _legend(fig: Any, axes: Sequence[Any]) -> None:
    """One legend for the figure, below its panels, from every panel's entries."""
    entries: dict[str, Any] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    if entries:
        fig.legend(list(entries.values()), list(entries), loc="outside lower center", ncols=2, fontsize=8)


def outcome_figure(plt: Any, results: Results, outcome: str) -> Any:
    """``outcome`` against every varied parameter, a panel each."""
    count = len(results.parameters)
    cols = min(count, 3)
    rows = math.ceil(count / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.6 * rows + 1.0), squeeze=False,
                             layout="constrained")
    panels = list(axes.flat)
    for ax, parameter in zip(panels, results.parameters, strict=False):
        _outcome_panel(ax, results, parameter, outcome)
    for ax in panels[count:]:
        ax.set_visible(False)
    fig.suptitle(f"{results.name}: {OUTCOMES[outcome]} against the varied parameters")
    _legend(fig, panels[:count])
    return fig


def map_figure(plt: Any, results: Results, key_x: str, key_y: str) -> Any:
    """The success map over two varied parameters: each run a point, coloured by its class."""
    px, py = results.parameter(key_x), results.parameter(key_y)
    cells = list(zip(px.cells, py.cells, strict=True))
    # runs sharing a cell stand side by side along a grid axis (x first)
    x = _axis_places(px, cells) if px.grid() else px.positions()
    y = _axis_places(py, cells) if py.grid() and not px.grid() else py.positions()
    fig, ax = plt.subplots(figsize=(7.0, 6.0), layout="constrained")
    for name, (label, color, marker) in CLASSES.items():
        mine = np.array([c == name for c in results.classes])
        if mine.any():
            ax.scatter(x[mine], y[mine], c=color, marker=marker, s=36, alpha=0.85, gid=name,
                       label=f"{label} ({int(mine.sum())})", zorder=3)
    _set_axis(ax, px, "x")
    _set_axis(ax, py, "y")
    ax.grid(True, alpha=0.3)
    ax.set_title(f"{results.name}: success map over {key_x} and {key_y}")
    _legend(fig, [ax])
    return fig


def map_pairs(results: Results, maps: Sequence[str] | None) -> list[tuple[str, str]]:
    """The success maps to draw: each ``KEY_X,KEY_Y`` asked for, else every pair of the
    first :data:`MAP_KEYS` varied keys (none with fewer than two)."""
    if maps:
        pairs = []
        for text in maps:
            parts = [p.strip() for p in text.split(",")]
            if len(parts) != 2 or not all(parts):
                raise PlotError(f"--map expects KEY_X,KEY_Y (two varied keys by their dotted paths), got {text!r}")
            if parts[0] == parts[1]:
                raise PlotError(f"a success map needs two different varied keys, got {parts[0]!r} twice")
            pairs.append((results.parameter(parts[0]).key, results.parameter(parts[1]).key))
        return pairs
    return list(combinations([p.key for p in results.parameters[:MAP_KEYS]], 2))


def campaign_figures(results: Results, maps: Sequence[str] | None = None,
                     note: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The campaign's figures by file name: ``outcome_COLUMN.png`` per outcome and
    ``map_KEY_X_vs_KEY_Y.png`` per success map; ``note`` is told why a map is missing."""
    if not results.parameters:
        raise PlotError(f"{results.path} has no varied keys (no column between seed and status): "
                        "nothing to plot the outcomes against")
    pairs = map_pairs(results, maps)
    if not pairs and note is not None:
        note(f"no success map: {results.path} varies one key ({results.parameters[0].key}); a map needs two")
    plt = pyplot()
    makers: list[tuple[str, Callable[..., Any], tuple[str, ...]]] = [
        (f"outcome_{name}.png", outcome_figure, (name,)) for name in OUTCOMES]
    makers += [(f"map_{x}_vs_{y}.png", map_figure, (x, y)) for x, y in pairs]
    figs: dict[str, Any] = {}
    try:
        for file_name, make, args in makers:
            figs[file_name] = make(plt, results, *args)
    except BaseException:
        for fig in figs.values():
            plt.close(fig)
        raise
    return figs


def plot_campaign(campaign_dir: Path, out_dir: Path | None = None, maps: Sequence[str] | None = None,
                  note: Callable[[str], None] | None = None) -> list[Path]:
    """Write the figures of the campaign in ``campaign_dir`` (see :func:`campaign_figures`)
    into ``out_dir`` (default ``campaign_dir/figures``); returns the files written."""
    plt = pyplot()
    figs = campaign_figures(read_results(Path(campaign_dir)), maps, note)
    out = Path(out_dir) if out_dir is not None else Path(campaign_dir) / "figures"
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figs.items():
        fig.savefig(out / name, dpi=_DPI)
        plt.close(fig)
        written.append(out / name)
    return written


def plot_folder(folder: Path, out_dir: Path | None = None, maps: Sequence[str] | None = None,
                note: Callable[[str], None] | None = None) -> list[Path]:
    """A campaign's figures when ``folder`` holds results.csv, a run's otherwise."""
    if (Path(folder) / RESULTS_CSV).is_file():
        return plot_campaign(folder, out_dir, maps, note)
    if maps:
        raise PlotError(f"{folder} has no {RESULTS_CSV}: --map is for a folder written by formation campaign")
    return plot_run(folder, out_dir)


def plot_command(folder: str, out: str | None, maps: Sequence[str] | None) -> int:
    """``formation plot DIR``: print each file written, 0; or the problem on stderr, 1."""
    def note(text: str) -> None:
        print(f"formation plot: {text}", file=sys.stderr)

    try:
        written = plot_folder(Path(folder), Path(out) if out else None, maps, note)
    except PlotError as err:
        note(str(err))
        return 1
    for path in written:
        print(path)
    return 0
