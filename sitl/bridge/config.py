"""How a bridge runs: :class:`BridgeConfig`, checked and normalised when it is made."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from aircraft import Vehicle
from contract import DEFAULT_HOME, Clock, EkfOrigin, Fault, Home, LinkModel, tick_count
from contract.wire import GUIDED_TIMEOUT_S, mode_named
from sitl.arduplane import resolve_rates_hz
from sitl.records import check_record_names

_POSITIVE = (
    "duration_s", "guidance_hz", "telemetry_hz", "speedup",
    "failsafe_timeout_s", "lockstep_timeout_s", "startup_timeout_s",
)


@dataclass(frozen=True)
class BridgeConfig:
    """How a bridge runs. Times are simulation seconds unless they say wall.

    guidance_hz: tick rate; vehicles advance 1 / guidance_hz per tick.
    telemetry_hz: default rate of LOCAL_POSITION_NED, ATTITUDE, VFR_HUD and
    NAV_CONTROLLER_OUTPUT; guidance_hz / telemetry_hz must be a whole number.
    clock: a :class:`Clock` (or its value, "lockstep" or "realtime"); speedup: sim
    seconds per wall second (realtime).
    bind_host, bind_port: the UDP endpoint (port 0 picks a free one, see Bridge.port).
    outputs: extra (host, port) destinations that get telemetry without speaking first.
    failsafe_timeout_s: every system's GUIDED_TIMEOUT at the start: sim seconds a forced
    attitude (SET_ATTITUDE_TARGET) holds before GUIDED navigation takes over.
    lockstep_timeout_s: wall seconds to wait for a lockstep answer once one has come
    (or once the startup wait has passed); startup_timeout_s: wall seconds to wait for
    the first one. home_*: the NED origin (see :attr:`home`). start_unix_s: wall-clock
    stamp of t = 0 in tlogs and SYSTEM_TIME (fixed, so files are deterministic).
    out_dir: where tlogs, truth.npz and bridge.json go (None records nothing).
    message_rates_hz: per-message rate overrides, e.g. (("GLOBAL_POSITION_INT", 10.0),);
    0 turns a stream off.
    start_modes: each vehicle's flight mode at the start ("LOITER", "GUIDED", "CIRCLE"
    or "RTL"), in vehicle order; empty: LOITER for every vehicle.
    origins: each vehicle's EKF origin and home, in vehicle order; a vehicle without one
    has the mission's home (as GPS_GLOBAL_ORIGIN says it).
    link: every aircraft's radio (:mod:`sitl.radio.radio`; the default is perfect);
    faults: what happens to which aircraft when (:mod:`sitl.bridge.faults`).
    end_mode: the mode the guidance switches every aircraft to when the mission ends
    ("LOITER" or "RTL", the mission's on_end; None: none, the run ends at duration_s). With
    one the bridge flies on past duration_s, up to end_window_s, until every aircraft is in
    it and a HEARTBEAT has shown it; those ticks are not in the truth record.
    """

    duration_s: float
    guidance_hz: float = 20.0
    telemetry_hz: float = 20.0
    clock: Clock = Clock.LOCKSTEP
    speedup: float = 1.0
    bind_host: str = "127.0.0.1"
    bind_port: int = 14560
    outputs: tuple[tuple[str, int], ...] = ()
    failsafe_timeout_s: float = GUIDED_TIMEOUT_S
    lockstep_timeout_s: float = 1.0
    startup_timeout_s: float = 30.0
    home_lat_deg: float = DEFAULT_HOME.lat_deg
    home_lon_deg: float = DEFAULT_HOME.lon_deg
    home_alt_m: float = DEFAULT_HOME.alt_m
    start_unix_s: float = 1_767_225_600.0
    out_dir: Path | None = None
    message_rates_hz: tuple[tuple[str, float], ...] = ()
    start_modes: tuple[str, ...] = ()
    origins: tuple[EkfOrigin, ...] = ()
    link: LinkModel = field(default_factory=LinkModel)
    faults: tuple[Fault, ...] = ()
    end_mode: str | None = None
    end_window_s: float = 10.0

    def __post_init__(self) -> None:
        for name in _POSITIVE:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"BridgeConfig.{name} must be a positive finite number, got {value!r}")
        ratio = self.guidance_hz / self.telemetry_hz
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ValueError(
                f"BridgeConfig.telemetry_hz ({self.telemetry_hz}) must divide guidance_hz "
                f"({self.guidance_hz}) into a whole number of ticks"
            )
        try:
            clock = Clock(self.clock)
        except ValueError:
            raise ValueError(f"BridgeConfig.clock must be one of {', '.join(Clock)}, got {self.clock!r}") from None
        if not (isinstance(self.bind_port, int) and 0 <= self.bind_port <= 65535):
            raise ValueError(f"BridgeConfig.bind_port must be 0..65535, got {self.bind_port!r}")
        outputs = tuple(tuple(o) for o in self.outputs)
        for output in outputs:
            if not (len(output) == 2 and isinstance(output[0], str) and isinstance(output[1], int)
                    and 1 <= output[1] <= 65535):
                raise ValueError(f"BridgeConfig.outputs entries must be (host, port 1..65535), got {output!r}")
        for name in ("home_alt_m", "start_unix_s"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"BridgeConfig.{name} must be finite, got {getattr(self, name)!r}")
        Home(self.home_lat_deg, self.home_lon_deg, self.home_alt_m)  # raises on latitude or longitude
        if self.start_unix_s < 0:
            raise ValueError(f"BridgeConfig.start_unix_s must not be negative, got {self.start_unix_s}")
        rates = dict(self.message_rates_hz)
        for name, rate in rates.items():
            if not (math.isfinite(rate) and rate >= 0):
                raise ValueError(f"BridgeConfig.message_rates_hz[{name!r}] must be >= 0, got {rate!r}")
        resolve_rates_hz(self.telemetry_hz, rates)  # raises on unknown stream names
        modes = tuple(self.start_modes)
        for mode in modes:
            try:
                mode_named(mode)
            except ValueError as error:
                raise ValueError(f"BridgeConfig.start_modes: {error}") from None
        if self.end_mode is not None:
            try:
                mode_named(self.end_mode)
            except ValueError as error:
                raise ValueError(f"BridgeConfig.end_mode: {error}") from None
        if not (math.isfinite(self.end_window_s) and self.end_window_s >= 0):
            raise ValueError(f"BridgeConfig.end_window_s must be a finite time >= 0, got {self.end_window_s!r}")
        if not isinstance(self.link, LinkModel):
            raise ValueError(f"BridgeConfig.link must be a LinkModel, got {self.link!r}")
        origins = tuple(self.origins)
        if not all(isinstance(o, EkfOrigin) for o in origins):
            raise ValueError(f"BridgeConfig.origins must be EkfOrigins, got {origins!r}")
        object.__setattr__(self, "origins", origins)
        faults = tuple(self.faults)
        if not all(isinstance(f, Fault) for f in faults):
            raise ValueError(f"BridgeConfig.faults must be Faults, got {faults!r}")
        object.__setattr__(self, "faults", faults)
        # Frozen: the normalised values are set once, here.
        object.__setattr__(self, "clock", clock)
        object.__setattr__(self, "outputs", outputs)
        object.__setattr__(self, "message_rates_hz", tuple(rates.items()))
        object.__setattr__(self, "start_modes", modes)
        if self.out_dir is not None:
            object.__setattr__(self, "out_dir", Path(self.out_dir))

    @property
    def home(self) -> Home:
        """The NED origin."""
        return Home(self.home_lat_deg, self.home_lon_deg, self.home_alt_m)

    def origin_of(self, index: int) -> EkfOrigin:
        """The EKF origin of vehicle ``index``."""
        if index < len(self.origins):
            return self.origins[index]
        return EkfOrigin.at(self.home_lat_deg, self.home_lon_deg, self.home_alt_m)

    @property
    def tick_s(self) -> float:
        return 1.0 / self.guidance_hz

    @property
    def n_ticks(self) -> int:
        """Ticks to reach duration_s (the last tick may end past it when it isn't a multiple)."""
        return tick_count(self.duration_s, self.guidance_hz)


def check_fleet(vehicles: Sequence[Vehicle], config: BridgeConfig) -> None:
    """Raise ValueError unless a bridge can host ``vehicles`` as ``config`` says."""
    if not vehicles:
        raise ValueError("a bridge needs at least one vehicle")
    if len(vehicles) > 254:
        raise ValueError(f"at most 254 vehicles (MAVLink system ids 1..254), got {len(vehicles)}")
    names = [v.name for v in vehicles]
    if len(set(names)) != len(names) or not all(names):
        raise ValueError(f"vehicle names must be unique and non-empty, got {names}")
    if config.out_dir is not None:
        check_record_names(names)
    if config.start_modes and len(config.start_modes) != len(vehicles):
        raise ValueError(f"{len(config.start_modes)} start modes for {len(vehicles)} vehicles")
    for vehicle in vehicles:
        steps = config.tick_s / vehicle.physics_dt_s
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            raise ValueError(
                f"{vehicle.name}: a tick of {config.tick_s} s is not a whole number of its "
                f"{vehicle.physics_dt_s} s physics steps"
            )
