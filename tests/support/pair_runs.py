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

# A GUIDED timeout shorter than ArduPlane's 3 s, so that a failsafe falls well inside the
# 10 s run.
[sitl]
failsafe_timeout_s = 1.0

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


def pair_mission(tmp_path: Path, **changes) -> Path:
    path = tmp_path / "pair.toml"
    path.write_text(PAIR.format(**{**PAIR_DEFAULTS, **changes}))
    return path
