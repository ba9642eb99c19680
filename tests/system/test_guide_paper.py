"""The paper's example (Sec. V-A) through the guidance's real output: roll-only bank
commands flown by ideal unicycles as omega = g tan(phi) / v, and airspeeds sent past a
deadband or at the refresh. The steady state is still what Proposition 1 predicts."""

import dataclasses
import math

import pytest
from arduplane_fake import ROOT, VehicleArduPlane

from guidance.guide import GuidanceClient
from sitl.mission import load_mission

PARAMS = {"ROLL_LIMIT_DEG": 45.0, "AIRSPEED_MIN": 0.0, "AIRSPEED_MAX": 100.0}


def test_the_paper_example_flown_by_bank_commands_matches_prop_1(tmp_path):
    # left in GUIDED at the end: the state read below is the law's steady state, not the
    # loiter an end mode would turn it into
    mission = dataclasses.replace(load_mission(ROOT / "missions" / "paper_example.toml"), on_end="guided")
    fake = VehicleArduPlane(mission, params=PARAMS)
    client = GuidanceClient(mission, f"udpout:127.0.0.1:{fake.port}", tmp_path)
    fake.start()
    try:
        client.run()
    finally:
        fake.join()
    v0, w0 = 0.06, 0.05  # Sec. V-A
    v1 = math.hypot(v0 - w0 * -0.1, w0 * -0.1)  # eq. (14), p_bar_01 = (-0.1, -0.1)
    v2 = math.hypot(v1 - w0 * 0.2, 0.0)  # eq. (14), p_bar_12 = (0, 0.2)
    state = {name: fake.aircraft[mission.system_id(name)].vehicle.state for name in ("v0", "v1", "v2")}
    # float32 MAVLink fields limit the match to about 1e-6 relative here (measured 7e-7)
    assert state["v1"].airspeed_mps == pytest.approx(v1, rel=1e-5)
    assert state["v2"].airspeed_mps == pytest.approx(v2, rel=1e-5)
    for name in ("v0", "v1", "v2"):
        assert state[name].turn_rate_rps == pytest.approx(w0, rel=1e-5)
    # each on its adjoint orbit (Prop 1): at its parent's pose composed with its offset,
    # [forward, right] in the parent's frame, all read at one instant (measured 6e-8 m; the
    # mission's tolerance is 5e-3)
    for name, parent in (("v1", "v0"), ("v2", "v1")):
        p, offset = state[parent], mission.tree.member(name).offset
        forward_m, right_m = offset.forward_m, offset.right_m
        c, s_ = math.cos(p.heading_rad), math.sin(p.heading_rad)
        error = math.hypot(state[name].north_m - (p.north_m + c * forward_m - s_ * right_m),
                           state[name].east_m - (p.east_m + s_ * forward_m + c * right_m))
        assert error < 1e-6
    # GUIDED_CHANGE_SPEED went 1182 times (measured) where every tick would be 16 002: the deadband
    # holds it through the join, the refresh sends the exact steady value
    assert client.result.airspeed_commands_sent < 1800
    assert client.result.command_failures == 0
