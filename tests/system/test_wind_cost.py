"""What a steady wind costs a follower of a ground-referenced turning leader (docs/formations.md,
"A steady wind"; docs/paper.md §8), at a long and a short length scale, c172p and skywalker.

Behind a virtual leader circling a point on the ground, each lap the wind swings the
follower's airspeed by +-||w|| and its air-relative turn rate around the circle; the law flies
over the ground with the WIND message (exact in steady wind), and the guidance sends the
airspeed ramps the orbit demands as GUIDED_CHANGE_SPEED slews. A wind estimate off by dw
leaves L atanh(||dw|| / k1) (docs/paper.md §8): with WIND exact that is nothing, and what a
wind costs beyond the calm error is the inner loop's lap-mean push on the swing, which grows
with L / k1. Each case flies one follower for 240 s and compares the settled half (its second
half, summary.json) with the same flight in calm air.
"""

import pytest

from contract import envelope_for
from sitl.mission import load_mission
from sitl.runs import run_mission

pytestmark = [pytest.mark.sitl, pytest.mark.jsbsim]

DURATION_S = 240.0
#: (airspeed m/s, circle radius m, k1 m/s, k2 rad/s, wind m/s) per aircraft: the c172p of the
#: held-out V (576 m at 46.5 m/s, 4.6 deg/s) in a 5.4 m/s wind; the skywalker at 15.5 m/s on
#: 400 m (2.2 deg/s) in 4 m/s, a quarter of its airspeed.
CASES = {"c172p": (46.5, 576.0, 3.0, 0.15, 5.4), "skywalker": (15.5, 400.0, 1.5, 0.3, 4.0)}


def ground_circle(aircraft: str, length_scale_m: float, wind_mps: float) -> str:
    """The mission: one follower on a virtual leader circling a point on the ground."""
    airspeed, radius, k1, k2, _ = CASES[aircraft]
    return f"""[mission]
name = "wind_cost_{aircraft}"
duration_s = {DURATION_S}
tolerance_m = 5.0

[rates]
physics_hz = 120.0
guidance_hz = 10.0

[gains]
k1_mps = {k1}
k2_rps = {k2}
saturation = "radial"
length_scale_m = {length_scale_m}

[wind]
north_mps = 0.0
east_mps = {wind_mps}

[leader]
name = "track"
virtual = true
frame = "ground"
altitude_m = 150.0

[[leader.segments]]
duration_s = {DURATION_S}
airspeed_mps = {airspeed}
turn_rate_rps = {airspeed / radius!r}

[[vehicles]]
name = "slot"
aircraft = "{aircraft}"
parent = "track"
offset_m = [0.0, 0.0]
north_m = -10.0
east_m = -5.0
altitude_m = 150.0
airspeed_mps = {airspeed}
"""


def slot(tmp_path, aircraft: str, length_scale_m: float, wind_mps: float) -> dict:
    folder = tmp_path / f"{aircraft}_L{length_scale_m:g}_w{wind_mps:g}"
    folder.mkdir()
    path = folder / "mission.toml"
    path.write_text(ground_circle(aircraft, length_scale_m, wind_mps))
    summary = run_mission(load_mission(path), folder / "run", rerun=False).summary
    assert summary["ok"], summary["checks"]
    return next(v for v in summary["vehicles"] if v["name"] == "slot")


#: The slot's settled RMS error, m, per (aircraft, L m, wind m/s), measured on one lockstep run
#: each (lockstep runs repeat to the last digit). What the wind adds is the inner loop's
#: swing error, not the wind estimate's (WIND is exact here): 0.64 / 0.37 m for the skywalker
#: and 1.27 / 0.66 m for the c172p at L = 60 / 20 m; before the airspeed slews the c172p's was
#: 3.5 / 1.4 m in its 5.4 m/s (docs/formations.md).
MEASURED_RMS_M = {
    ("skywalker", 60.0, 0.0): 0.1121, ("skywalker", 60.0, 4.0): 0.7467,
    ("skywalker", 20.0, 0.0): 0.01956, ("skywalker", 20.0, 4.0): 0.3910,
    ("c172p", 60.0, 0.0): 0.05262, ("c172p", 60.0, 5.4): 1.320,
    ("c172p", 20.0, 0.0): 0.01955, ("c172p", 20.0, 5.4): 0.6758,
}
#: Allowed over the measured value, as in test_formations.py.
MARGIN = 1.5


@pytest.mark.parametrize("aircraft", list(CASES))
@pytest.mark.parametrize("length_scale_m", [60.0, 20.0])
def test_a_steady_wind_costs_a_ground_referenced_follower_what_was_measured(tmp_path, aircraft, length_scale_m):
    wind_mps = CASES[aircraft][4]
    calm, windy = (slot(tmp_path, aircraft, length_scale_m, w) for w in (0.0, wind_mps))
    for v, w in ((calm, 0.0), (windy, wind_mps)):
        assert v["formation_error_rms_m"] < MARGIN * MEASURED_RMS_M[(aircraft, length_scale_m, w)]
        # the wind the law flew is the true one (WIND in steady wind): by L atanh(|dw| / k1)
        # the estimate costs nothing, so what the wind adds is the inner loop's
        assert v["wind_used_rms_error_mps"] < 1e-6
        # and the law kept the airspeed inside the envelope through the +-||w|| swing
        envelope = envelope_for(aircraft)
        assert envelope.min_airspeed_mps <= v["min_airspeed_mps"] and v["max_airspeed_mps"] <= envelope.max_airspeed_mps
