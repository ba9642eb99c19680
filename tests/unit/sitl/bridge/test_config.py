"""BridgeConfig and Bridge refuse what they can't run, with messages that say why."""

from pathlib import Path

import pytest

from aircraft import Unicycle
from sitl.bridge import Bridge, BridgeConfig


def test_defaults():
    config = BridgeConfig(duration_s=60.0)
    assert config.clock == "lockstep" and config.bind_host == "127.0.0.1" and config.bind_port == 14560
    assert config.tick_s == 0.05 and config.n_ticks == 1200
    assert config.out_dir is None
    assert config.failsafe_timeout_s == 3.0  # ArduPlane's GUIDED_TIMEOUT default
    assert config.start_modes == ()


def test_duration_that_is_not_a_whole_number_of_ticks_rounds_up():
    assert BridgeConfig(duration_s=1.01).n_ticks == 21
    assert BridgeConfig(duration_s=0.3).n_ticks == 6  # 0.3 * 20 is 6.000000000000001


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"duration_s": 0.0}, "duration_s"),
        ({"duration_s": float("nan")}, "duration_s"),
        ({"guidance_hz": -20.0}, "guidance_hz"),
        ({"telemetry_hz": 0.0}, "telemetry_hz"),
        ({"telemetry_hz": 15.0}, "divide"),
        ({"telemetry_hz": 40.0}, "divide"),
        ({"clock": "fast"}, "clock"),
        ({"speedup": 0.0}, "speedup"),
        ({"bind_port": 70000}, "bind_port"),
        ({"outputs": (("127.0.0.1", 0),)}, "outputs"),
        ({"outputs": (("127.0.0.1",),)}, "outputs"),
        ({"failsafe_timeout_s": 0.0}, "failsafe_timeout_s"),
        ({"lockstep_timeout_s": -1.0}, "lockstep_timeout_s"),
        ({"startup_timeout_s": float("inf")}, "startup_timeout_s"),
        ({"home_lat_deg": 91.0}, "latitude"),
        ({"home_lon_deg": -181.0}, "longitude"),
        ({"home_alt_m": float("nan")}, "home_alt_m"),
        ({"start_unix_s": -1.0}, "start_unix_s"),
        ({"message_rates_hz": (("ATTITUDE", -1.0),)}, "ATTITUDE"),
        ({"message_rates_hz": (("BATTERY_STATUS", 1.0),)}, "BATTERY_STATUS"),
        ({"start_modes": ("AUTO",)}, "start_modes"),
        ({"start_modes": ("guided",)}, "start_modes"),
    ],
)
def test_invalid_configs(overrides, message):
    with pytest.raises(ValueError, match=message):
        BridgeConfig(**{"duration_s": 10.0, **overrides})


def test_values_are_normalised():
    config = BridgeConfig(duration_s=1.0, outputs=[["localhost", 14550]], out_dir="runs/x",
                          message_rates_hz={"ATTITUDE": 5.0}, start_modes=["RTL"])
    assert config.outputs == (("localhost", 14550),)
    assert config.out_dir == Path("runs/x")
    assert config.message_rates_hz == (("ATTITUDE", 5.0),)
    assert config.start_modes == ("RTL",)


def make(vehicles, **overrides):
    return Bridge(vehicles, BridgeConfig(**{"duration_s": 1.0, "bind_port": 0, **overrides}))


def test_bridge_needs_vehicles_with_unique_names():
    with pytest.raises(ValueError, match="at least one"):
        make([])
    with pytest.raises(ValueError, match="unique"):
        make([Unicycle("a"), Unicycle("a")])
    with pytest.raises(ValueError, match="paths"):
        make([Unicycle("../a")], out_dir=Path("/tmp/x"))


def test_one_start_mode_per_vehicle():
    with pytest.raises(ValueError, match="2 start modes for 1 vehicles"):
        make([Unicycle("a")], start_modes=("LOITER", "RTL"))


def test_a_tick_must_be_whole_physics_steps():
    with pytest.raises(ValueError, match="physics steps"):
        make([Unicycle("a", physics_dt_s=0.03)])  # 50 ms is not a multiple of 30 ms


@pytest.mark.sitl
def test_port_zero_binds_a_free_port_on_loopback():
    bridge = make([Unicycle("a")])
    try:
        assert bridge.port > 0
        other = make([Unicycle("a")])
        assert other.port != bridge.port
        other.close()
    finally:
        bridge.close()
    with pytest.raises(RuntimeError):
        bridge.run()  # closed: a bridge runs once
