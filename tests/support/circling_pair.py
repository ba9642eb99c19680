"""A leader circling with its wingman, both unicycles, for summaries of constructed truth."""

import math
from pathlib import Path

from sitl.mission import load_mission

#: A leader flying a circle and its wingman, both unicycles (the truth is constructed).
PAIR = """\
[mission]
name = "sideslip_pair"
duration_s = {duration_s}
tolerance_m = 0.5

[rates]
physics_hz = 100.0
guidance_hz = 10.0

[gains]
k1_mps = 0.5
k2_rps = 0.5
length_scale_m = 1.0

[leader]
name = "lead"

[[leader.segments]]
duration_s = {duration_s}
airspeed_mps = 2.0
turn_rate_rps = 0.1

[[vehicles]]
name = "lead"
aircraft = "unicycle"
airspeed_mps = 2.0

[[vehicles]]
name = "wing"
aircraft = "unicycle"
parent = "lead"
offset_m = [{forward_m}, {right_m}]
north_m = {forward_m}
east_m = {right_m}
airspeed_mps = 2.0
"""
#: A virtual leader turning, with one wingman.
VIRTUAL = """\
[mission]
name = "virtual_turn"
duration_s = 10.0

[gains]
k1_mps = 0.3
k2_rps = 0.3
length_scale_m = 1.0

[leader]
name = "ghost"
virtual = true
heading_deg = 30.0

[[leader.segments]]
duration_s = 10.0
airspeed_mps = 2.0
turn_rate_rps = 0.05

[[vehicles]]
name = "wing"
aircraft = "unicycle"
parent = "ghost"
offset_m = [-1.0, 0.0]
north_m = -1.0
airspeed_mps = 2.0
"""
SPEED_MPS, TURN_RPS = 2.0, 0.1
FORWARD_M, RIGHT_M = -5.0, 3.0
#: The leader's nose points this far right of its air-relative track (a sideslip).
SIDESLIP_RAD = 0.02


def pair_mission(tmp_path: Path, duration_s: float = 20.0):
    path = tmp_path / "pair.toml"
    path.write_text(PAIR.format(duration_s=duration_s, forward_m=FORWARD_M, right_m=RIGHT_M))
    return load_mission(path)


def circle(t: float, track0_rad: float = 0.0) -> tuple[float, float, float]:
    """(north, east, track) of a unicycle at SPEED_MPS turning TURN_RPS from the origin:
    the exact integral of (v cos chi, v sin chi), chi = chi0 + omega t."""
    chi = track0_rad + TURN_RPS * t
    radius = SPEED_MPS / TURN_RPS
    return radius * (math.sin(chi) - math.sin(track0_rad)), -radius * (math.cos(chi) - math.cos(track0_rad)), chi
