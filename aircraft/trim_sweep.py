"""Steady trims of the bundled JSBSim models, and the feed-forward tables made of them.

The autopilot adds to each of its loops the control a trimmed aircraft would need at
the present condition: angle of attack, elevator and the extra throttle of a turn as
functions of equivalent airspeed and bank (from JSBSim's level-turn trims), and the
level-flight throttle as a function of equivalent airspeed and altitude. The feedback
loops then only correct small residuals, which keeps the integrators quiet through
speed changes and turn entries.

Regenerate a model's table file with::

    python -m aircraft.trim_sweep c172p > aircraft/systems/c172p_feedforward.xml

Quantities are SI unless a name says otherwise; JSBSim's feet appear only at the
property interface and in the generated tables' breakpoints.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

from aircraft.jsbsim_loader import new_fdm, start_engines, trim_quietly
from contract import FT_M, KT_MPS

REFERENCE_HOME_ALT_M = 488.0

# Sweep grids per model: equivalent airspeeds (m/s) spanning stall to full throttle, and
# altitudes above a home at REFERENCE_HOME_ALT_M covering the envelope.
SWEEPS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "c172p": (tuple(float(v) for v in range(22, 70, 2)), (100.0, 300.0, 800.0, 1500.0)),
    "J3Cub": (tuple(float(v) for v in range(16, 46, 2)), (100.0, 300.0, 800.0, 1500.0)),
    "skywalker": (tuple(float(v) for v in range(7, 27)), (100.0, 300.0, 800.0, 1500.0)),
}
BANKS_DEG = (0.0, 15.0, 30.0, 45.0, 60.0)  # bank breakpoints of the turn tables
TABLE_ALTITUDE_M = 300.0  # altitude of the turn tables


def mixture_for(density_ratio: float) -> float:
    """The autopilot's mixture schedule (formation_autopilot.xml): the density ratio,
    kept in [0.5, 1] (constant fuel-air ratio)."""
    return min(max(density_ratio, 0.5), 1.0)


@dataclass(frozen=True)
class TrimPoint:
    """One steady level trim: true and equivalent airspeed (m/s), altitude above home
    (m), bank, angle of attack and pitch (rad), throttle and elevator (normalised)."""

    airspeed_mps: float
    equivalent_airspeed_mps: float
    altitude_m: float
    bank_rad: float
    alpha_rad: float
    pitch_rad: float
    throttle_norm: float
    elevator_norm: float


def trim_level(
    model: str,
    altitude_m: float,
    airspeed_mps: float | None = None,
    equivalent_airspeed_mps: float | None = None,
    bank_rad: float = 0.0,
    home_alt_m: float = REFERENCE_HOME_ALT_M,
) -> TrimPoint | None:
    """Trim the bare model (no autopilot) in level flight, wings level or in a steady
    turn at ``bank_rad``; None when JSBSim finds no trim or the trim needs more than full
    throttle. Give exactly one of the two airspeeds."""
    if (airspeed_mps is None) == (equivalent_airspeed_mps is None):
        raise ValueError("give exactly one of airspeed_mps and equivalent_airspeed_mps")
    fdm = new_fdm(model, 1.0 / 120.0, autopilot=False)
    fdm["ic/terrain-elevation-ft"] = home_alt_m / FT_M
    fdm["ic/h-sl-ft"] = (home_alt_m + altitude_m) / FT_M
    if airspeed_mps is not None:
        fdm["ic/vt-fps"] = airspeed_mps / FT_M
    elif equivalent_airspeed_mps is not None:
        fdm["ic/ve-kts"] = equivalent_airspeed_mps / KT_MPS
    fdm["ic/phi-rad"] = bank_rad
    fdm.run_ic()
    start_engines(fdm)
    fdm["fcs/mixture-cmd-norm"] = mixture_for(fdm["atmosphere/sigma"])
    ok, _ = trim_quietly(fdm, mode=1 if bank_rad == 0.0 else 5)  # 5: steady turn
    if not ok or fdm["fcs/throttle-cmd-norm"] > 1.0:
        return None
    return TrimPoint(
        airspeed_mps=fdm["velocities/vtrue-fps"] * FT_M,
        equivalent_airspeed_mps=fdm["velocities/ve-fps"] * FT_M,
        altitude_m=altitude_m,
        bank_rad=fdm["attitude/phi-rad"],
        alpha_rad=fdm["aero/alpha-rad"],
        pitch_rad=fdm["attitude/theta-rad"],
        throttle_norm=fdm["fcs/throttle-cmd-norm"],
        elevator_norm=fdm["fcs/pitch-trim-cmd-norm"],
    )


def _fill(column: list[float | None]) -> list[float]:
    """Replace untrimmable entries by their nearest trimmable neighbour (JSBSim tables
    hold their end values outside the data, so the edges behave the same way)."""
    known = {k: value for k, value in enumerate(column) if value is not None}
    if not known:
        raise ValueError("no trimmable point in a table column")
    return [known[min(known, key=lambda j: abs(j - k))] for k in range(len(column))]


def _fill_turns(grid: list[list[float | None]]) -> list[list[float]]:
    """Fill a bank-by-airspeed grid (``grid[bank][speed]``): an untrimmable steep turn
    takes the value of the steepest trimmable bank at the same airspeed, then airspeeds
    with no trim at all take their nearest neighbour's. (These cells lie outside the
    bank limit the autopilot enforces at low speed, so only their continuity matters.)"""
    filled = [list(column) for column in grid]
    for r in range(len(grid[0])):
        for c in range(1, len(grid)):
            if filled[c][r] is None:
                filled[c][r] = filled[c - 1][r]
    return [_fill(column) for column in filled]


def _table_2d(row_var: str, column_var: str, rows: list[float], columns: list[float], data: list[list[float]]) -> str:
    """A JSBSim 2-D table; ``data[c][r]`` is the value at column c, row r."""
    lines = [
        "        <table>",
        f'          <independentVar lookup="row"> {row_var} </independentVar>',
        f'          <independentVar lookup="column"> {column_var} </independentVar>',
        "          <tableData>",
        "                    " + "  ".join(f"{c:9.4f}" for c in columns),
    ]
    for r, row in enumerate(rows):
        lines.append(f"          {row:8.2f}  " + "  ".join(f"{data[c][r]:9.5f}" for c in range(len(columns))))
    lines += ["          </tableData>", "        </table>"]
    return "\n".join(lines)


@dataclass(frozen=True)
class _FeedforwardTables:
    """The trimmed values behind the feed-forward tables, per row of equivalent airspeed."""

    ve_fps: list[float]
    banks_rad: list[float]
    alpha: list[list[float]]
    elevator: list[list[float]]
    turn_throttle: list[list[float]]
    h_ft: list[float]
    level_throttle: list[list[float]]


def _trim_tables(model: str) -> _FeedforwardTables:
    """Trim ``model`` over its sweep: level turns at each bank, level flight at each altitude."""
    speeds_mps, altitudes_m = SWEEPS[model]
    banks_rad = [math.radians(b) for b in BANKS_DEG]
    turns = [
        [trim_level(model, TABLE_ALTITUDE_M, equivalent_airspeed_mps=v, bank_rad=b) for v in speeds_mps]
        for b in banks_rad
    ]
    # Throttle a turn needs beyond level flight at the same equivalent airspeed.
    level_throttle = [None if p is None else p.throttle_norm for p in turns[0]]
    turn_throttle = _fill_turns(
        [
            [
                None if p is None or t0 is None else p.throttle_norm - t0
                for p, t0 in zip(column, level_throttle, strict=True)
            ]
            for column in turns
        ]
    )
    throttle = []
    for altitude_m in altitudes_m:
        points = [trim_level(model, altitude_m, equivalent_airspeed_mps=v) for v in speeds_mps]
        throttle.append(_fill([None if p is None else p.throttle_norm for p in points]))
    return _FeedforwardTables(
        ve_fps=[v / FT_M for v in speeds_mps],
        banks_rad=banks_rad,
        alpha=_fill_turns([[None if p is None else p.alpha_rad for p in column] for column in turns]),
        elevator=_fill_turns([[None if p is None else p.elevator_norm for p in column] for column in turns]),
        turn_throttle=turn_throttle,
        h_ft=[(REFERENCE_HOME_ALT_M + a) / FT_M for a in altitudes_m],
        level_throttle=throttle,
    )


def _function_xml(name: str, table: str, comment: str) -> str:
    return (
        f"    <!-- {comment} -->\n"
        f'    <fcs_function name="{name}">\n      <function>\n{table}\n      </function>\n    </fcs_function>'
    )


def feedforward_system_xml(model: str) -> str:
    """The ``<system>`` file with ``model``'s feed-forward tables (see module docstring)."""
    _, altitudes_m = SWEEPS[model]
    t = _trim_tables(model)
    ve, bank = "velocities/ve-fps", "ap/ff/bank-abs-rad"
    body = "\n".join(
        [
            _function_xml(
                "ap/ff/alpha-rad", _table_2d(ve, bank, t.ve_fps, t.banks_rad, t.alpha), "angle of attack, rad"
            ),
            _function_xml("ap/ff/elevator-norm", _table_2d(ve, bank, t.ve_fps, t.banks_rad, t.elevator), "elevator"),
            _function_xml(
                "ap/ff/turn-throttle-norm",
                _table_2d(ve, bank, t.ve_fps, t.banks_rad, t.turn_throttle),
                "throttle beyond level flight in a turn",
            ),
            _function_xml(
                "ap/ff/level-throttle-norm",
                _table_2d(ve, "position/h-sl-ft", t.ve_fps, t.h_ft, t.level_throttle),
                "level-flight throttle by altitude above sea level, ft",
            ),
        ]
    )
    return f"""<?xml version="1.0"?>
<!--
  Feed-forward tables of the formation autopilot for the JSBSim model {model}, generated by
  `python -m aircraft.trim_sweep {model}` from trims of the bundled model (home at
  {REFERENCE_HOME_ALT_M:g} m above sea level). Rows: equivalent airspeed, ft/s. Turn tables (columns:
  absolute bank, rad) from level-turn trims {TABLE_ALTITUDE_M:g} m above home; level throttle at
  {", ".join(f"{a:g}" for a in altitudes_m)} m above home. Untrimmable points repeat their nearest neighbour.
  Outputs: ap/ff/alpha-rad, ap/ff/elevator-norm, ap/ff/throttle-norm.
-->
<system name="formation-feedforward-{model}">
  <channel name="ap-feedforward" execrate="8">
    <fcs_function name="ap/ff/bank-abs-rad">
      <function> <abs> <property> attitude/phi-rad </property> </abs> </function>
    </fcs_function>
{body}
    <summer name="ap/ff/throttle-norm">
      <input> ap/ff/level-throttle-norm </input>
      <input> ap/ff/turn-throttle-norm </input>
    </summer>
  </channel>
</system>
"""


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[1] not in SWEEPS:
        sys.stderr.write(f"usage: python -m aircraft.trim_sweep {{{','.join(SWEEPS)}}}\n")
        return 2
    sys.stdout.write(feedforward_system_xml(argv[1]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
