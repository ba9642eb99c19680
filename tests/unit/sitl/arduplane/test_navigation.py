"""The bridge's own navigation: LOITER, GUIDED and RTL circles, CIRCLE's bank, the radius
rule, stall prevention, and the modes a run starts in. The autopilots are flown without
sockets, tick by tick, as the bridge's loop flies them."""

import math

import numpy as np
import pytest
from scripted import fly_scripted

from aircraft import JSBSimAircraft, Unicycle
from contract import GRAVITY_MPS2, UNBOUNDED_UNICYCLE, envelope_for
from contract.wire import Mode
from guidance.law import wrap_angle
from guidance.mission import MissionError
from sitl.arduplane import HostedSystem, loiter_radius_m, resolve_rates_hz, stall_prevention_limit_rad
from sitl.bridge import BridgeConfig
from sitl.mission import load_mission
from sitl.records import load_truth

from helpers import REPO_ROOT

C172 = envelope_for("c172p")
TICK_S = 0.05


def hosted(vehicle, mode, **config):
    bridge_config = BridgeConfig(duration_s=1.0, **config)
    return HostedSystem(0, vehicle, bridge_config, resolve_rates_hz(20.0), mode)


def fly(system, seconds, start_s=0.0):
    """Fly ``seconds``; every tick's state (after it), as rows (north, east, altitude, bank)."""
    rows = []
    for k in range(round(seconds / TICK_S)):
        system.fly(start_s + k * TICK_S, TICK_S)
        state = system.advance(TICK_S)
        rows.append((state.north_m, state.east_m, state.altitude_m, state.bank_rad))
    return np.array(rows)


def test_loiter_widens_the_circle_to_what_the_aircraft_flies():
    # WP_LOITER_RAD 60 m; NAVL1_LIM_BANK 30 deg at 40 m/s: v^2 / (g tan 30 deg) = 282.6 m
    assert loiter_radius_m(60.0, 40.0, math.radians(30.0)) == pytest.approx(40.0**2 / (GRAVITY_MPS2 * math.tan(
        math.radians(30.0))))
    assert loiter_radius_m(500.0, 40.0, math.radians(30.0)) == 500.0
    assert loiter_radius_m(60.0, 40.0, 0.0) == 60.0  # 0: no widening, as ArduPlane's default


@pytest.mark.parametrize("wind", [(0.0, 0.0), (6.0, -4.0)])
def test_loiter_converges_onto_its_circle_about_the_start_point(wind):
    vehicle = Unicycle("u", 0.0, 0.0, 0.7, 40.0, 300.0, C172, 1 / 120)
    vehicle.set_wind(*wind)
    system = hosted(vehicle, Mode.LOITER)
    radius_m, direction = system.autopilot.loiter_circle(40.0)
    assert direction == 1  # WP_LOITER_RAD > 0: clockwise
    rows = fly(system, 300.0)
    distance = np.hypot(rows[:, 0], rows[:, 1])
    # the last 100 s: on the circle (measured: 3e-10 m in still air, 2.0 m in 7.2 m/s of wind)
    assert np.max(np.abs(distance[-2000:] - radius_m)) < (1.0 if wind == (0.0, 0.0) else 5.0)
    assert np.all(rows[-2000:, 3] > 0)  # right turns
    assert np.all(np.abs(rows[:, 3]) <= math.radians(45.0) + 1e-12)  # ROLL_LIMIT_DEG
    assert np.allclose(rows[:, 2], 300.0)


def test_a_counter_clockwise_loiter_when_the_radius_is_negative():
    system = hosted(Unicycle("u", 0.0, 0.0, 0.0, 40.0, 300.0, C172, 1 / 120), Mode.LOITER)
    system.params.set("WP_LOITER_RAD", -400.0)
    assert system.autopilot.loiter_circle(40.0) == (400.0, -1)
    rows = fly(system, 200.0)
    assert np.abs(np.hypot(rows[-400:, 0], rows[-400:, 1]) - 400.0).max() < 1.0
    assert np.all(rows[-400:, 3] < 0)


def test_rtl_flies_home_and_loiters_there_at_rtl_altitude():
    vehicle = Unicycle("u", 3000.0, -2000.0, 0.0, 40.0, 300.0, C172, 1 / 120)
    system = hosted(vehicle, Mode.RTL)
    radius_m, _ = system.autopilot.loiter_circle(40.0)
    rows = fly(system, 400.0)
    assert rows[-1, 2] == 100.0  # RTL_ALTITUDE; the unicycle holds its altitude command
    assert np.abs(np.hypot(rows[-1000:, 0], rows[-1000:, 1]) - radius_m).max() < 1.0


def test_circle_banks_a_third_of_the_roll_limit():
    system = hosted(Unicycle("u", 0.0, 0.0, 0.0, 40.0, 300.0, C172, 1 / 120), Mode.CIRCLE)
    rows = fly(system, 5.0)
    assert np.all(rows[:, 3] == math.radians(45.0) / 3)


def test_guided_loiters_about_the_point_where_it_was_entered():
    system = hosted(Unicycle("u", 500.0, 500.0, 2.0, 40.0, 300.0, C172, 1 / 120), Mode.GUIDED)
    radius_m, _ = system.autopilot.loiter_circle(40.0)
    rows = fly(system, 300.0)
    assert np.abs(np.hypot(rows[-1000:, 0] - 500.0, rows[-1000:, 1] - 500.0) - radius_m).max() < 1.0


def test_a_slow_unicycle_loiters_calmly():
    # the paper's 0.06 m/s vehicle: no bank limit but ArduPlane's 45 deg default, and a
    # turn-rate command that does not grow as the speed falls
    system = hosted(Unicycle("u", 0.0, 0.0, 0.0, 0.06, 0.0, UNBOUNDED_UNICYCLE, 0.01), Mode.LOITER)
    rows = fly(system, 200.0)
    turn_rps = GRAVITY_MPS2 * np.tan(rows[:, 3]) / 0.06
    # below the course loop's pi / (17 s / 2 pi) plus the circle's feed-forward 4 v / R
    assert np.max(np.abs(turn_rps)) < math.pi * 2 * math.pi / 17.0 + 4 * 0.06 / 60.0


def test_stall_prevention_limits_the_bank_below_the_load_factor_limit():
    # Plane::update_load_factor: 25 deg below AIRSPEED_MIN; else acos((AIRSPEED_MIN / v)^2)
    assert stall_prevention_limit_rad(0.7, 29.0, 30.0) == pytest.approx(math.radians(25.0))
    # 1.2 rad loads 1 / sqrt(cos 1.2) = 1.66 g, beyond 40 / 30
    assert stall_prevention_limit_rad(1.2, 40.0, 30.0) == pytest.approx(math.acos((30.0 / 40.0) ** 2))
    assert stall_prevention_limit_rad(0.7, 40.0, 30.0) == math.pi / 2  # 1.14 g: within 40 / 30, not limited
    assert stall_prevention_limit_rad(0.7, 31.0, 30.0) == pytest.approx(math.radians(25.0))  # at least 25 deg


def test_stall_prevention_is_off_by_default_and_on_when_set():
    system = hosted(Unicycle("u", 0.0, 0.0, 0.0, 31.0, 300.0, C172, 1 / 120), Mode.CIRCLE)
    system.params.set("ROLL_LIMIT_DEG", 45.0)
    system.params.set("AIRSPEED_CRUISE", 31.0)
    system.autopilot.targets.altitude_m = 300.0
    assert fly(system, 0.1)[-1, 3] == pytest.approx(math.radians(15.0))  # a third of 45: within 25
    system.autopilot.enter(Mode.GUIDED, system.state)
    system.autopilot.targets.forced_roll_rad, system.autopilot.targets.forced_roll_s = 0.7, 0.0
    assert fly(system, 0.05)[-1, 3] == pytest.approx(0.7)
    assert system.params.set("STALL_PREVENTION", 1.0)
    assert fly(system, 0.05)[-1, 3] == pytest.approx(math.radians(25.0))


def test_wrap_angle():
    assert wrap_angle(3 * math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(-3.0) == -3.0


@pytest.mark.sitl
def test_a_run_starts_in_the_modes_it_is_given(tmp_path):
    vehicles = [Unicycle(f"u{i}", 0.0, 1000.0 * i, 0.0, 40.0, 300.0, C172, 1 / 120) for i in range(4)]
    config = BridgeConfig(duration_s=1.0, bind_port=0, out_dir=tmp_path, startup_timeout_s=10.0,
                          start_modes=("LOITER", "GUIDED", "CIRCLE", "RTL"))
    _, client = fly_scripted(vehicles, config)
    truth = load_truth(tmp_path / "truth.npz")
    modes = [Mode.LOITER, Mode.GUIDED, Mode.CIRCLE, Mode.RTL]
    assert np.all(truth.mode == modes)
    assert [client.of("HEARTBEAT", s)[0].custom_mode for s in (1, 2, 3, 4)] == modes
    # nothing commands them, but none counts as on its own before GUIDED_TIMEOUT (3 s) has passed
    assert not np.any(truth.failsafe)
    assert truth.altitude_m[-1, 3] < 300.0  # RTL descends to 100 m


@pytest.mark.jsbsim
@pytest.mark.parametrize("wind", [(0.0, 0.0), (5.0, -3.0)])
def test_a_c172p_loiters_steadily(wind):
    aircraft = JSBSimAircraft("c", "c172p", 0.0, 0.0, 0.0, 40.0, 300.0)
    aircraft.set_wind(*wind)
    try:
        system = hosted(aircraft, Mode.LOITER)
        radius_m, _ = system.autopilot.loiter_circle(40.0)
        rows = fly(system, 240.0)
    finally:
        aircraft.close()
    distance = np.hypot(rows[:, 0], rows[:, 1])
    # the last minute: on the circle (measured: 1.5 m in still air, 3.9 m in 5.8 m/s of wind),
    # in still air at NAVL1_LIM_BANK's 30 deg (measured 30.07-30.09 deg), at 300 m (0.02 m)
    assert np.abs(distance[-1200:] - radius_m).max() < 10.0
    if wind == (0.0, 0.0):
        assert np.all(np.abs(rows[-1200:, 3] - math.radians(30.0)) < math.radians(1.0))
    assert np.abs(rows[-1200:, 2] - 300.0).max() < 1.0


def test_a_mission_names_each_vehicles_start_mode(tmp_path):
    text = (REPO_ROOT / "missions" / "paper_example.toml").read_text()
    # v1 starts in CIRCLE, v2 in RTL; v0 says nothing: LOITER
    text = text.replace('name = "v1"\n', 'name = "v1"\nmode = "CIRCLE"\n')
    text = text.replace('name = "v2"\n', 'name = "v2"\nmode = "RTL"\n')
    path = tmp_path / "modes.toml"
    path.write_text(text)
    assert [v.mode for v in load_mission(path).vehicles] == ["LOITER", "CIRCLE", "RTL"]
    path.write_text(text.replace('mode = "RTL"', 'mode = "AUTO"'))
    expected = r"vehicles\[2\]\.mode: expected one of 'LOITER', 'GUIDED', 'CIRCLE', 'RTL'"
    with pytest.raises(MissionError, match=expected):
        load_mission(path)
