"""A leader and one wingman as a mission file, with keys to change: the pair that run checks fly."""

from pathlib import Path

PAIR = """\
[mission]
name = "pair"
duration_s = {duration_s}
tolerance_m = {tolerance_m}

[rates]
physics_hz = 100.0
guidance_hz = 20.0

[gains]
k1_mps = 0.5
k2_rps = 0.5
length_scale_m = 1.0

[leader]
name = "lead"

[[leader.segments]]
duration_s = 10.0
airspeed_mps = 2.0

[[vehicles]]
name = "lead"
aircraft = "unicycle"
airspeed_mps = 2.0

[[vehicles]]
name = "wing"
aircraft = "{wing_aircraft}"
parent = "lead"
offset_m = [-5.0, 0.0]
north_m = -5.0
east_m = {wing_east_m}
airspeed_mps = 2.0
"""
PAIR_DEFAULTS = {"duration_s": 10.0, "tolerance_m": 0.5, "wing_east_m": 0.0, "wing_aircraft": "unicycle"}

#: One c172p from the lowest height JSBSim trims at (20 m, aircraft/jsbsim_aircraft.py),
#: slowed to the envelope's minimum airspeed in the steepest turn a mission may ask for
#: there (45 deg of bank is g tan(45 deg) / 30 m/s = 18.7 deg/s; the validator refuses more):
#: the inner loop and its protection must keep it above stall and ground.


def pair_mission(tmp_path: Path, **changes) -> Path:
    path = tmp_path / "pair.toml"
    path.write_text(PAIR.format(**{**PAIR_DEFAULTS, **changes}))
    return path
