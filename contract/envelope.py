"""Flight envelopes: the airspeed, bank and climb limits a command is clamped to.

Per-aircraft numbers live in ``contract/envelopes.toml`` (data, not code); the unicycle
uses :data:`UNBOUNDED_UNICYCLE` unless a mission gives it limits.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import cache, cached_property
from importlib import resources

from contract.units import GRAVITY_MPS2, coordinated_bank_rad, coordinated_turn_rate_rps

# Below a right angle by one float step: a coordinated turn needs |phi| < pi/2.
_LEVEL_TURN_BANK_RAD = math.nextafter(math.pi / 2, 0.0)


@dataclass(frozen=True)
class FlownCommand:
    """The command a vehicle actually flies after envelope clamping.

    airspeed_mps: true airspeed, m/s. turn_rate_rps: the track rate flown, rad/s; for a
    bank command, the coordinated-turn equivalent g tan(bank_rad) / airspeed_mps.
    altitude_m: m above home. bank_rad: the bank angle held, rad, right wing down
    positive; None for a track-rate command. The flags say which part was changed.
    """

    airspeed_mps: float
    turn_rate_rps: float
    altitude_m: float
    airspeed_clamped: bool = False
    turn_rate_clamped: bool = False
    altitude_clamped: bool = False
    rejected_non_finite: bool = False
    bank_rad: float | None = None
    bank_clamped: bool = False

    @property
    def clamped(self) -> bool:
        """True when any part of the request was changed to fit the envelope."""
        return (
            self.airspeed_clamped
            or self.turn_rate_clamped
            or self.altitude_clamped
            or self.rejected_non_finite
            or self.bank_clamped
        )

    @property
    def fallback(self) -> tuple[float, float, float]:
        """(airspeed, turn rate, altitude) to fly in place of a non-finite track-rate request."""
        return (self.airspeed_mps, self.turn_rate_rps, self.altitude_m)

    @property
    def bank_fallback(self) -> tuple[float, float, float]:
        """(airspeed, bank, altitude) to fly in place of a non-finite bank request.

        After a track-rate command the bank is that turn's coordinated bank atan(v omega / g).
        """
        bank_rad = self.bank_rad
        if bank_rad is None:
            bank_rad = coordinated_bank_rad(self.airspeed_mps, self.turn_rate_rps)
        return (self.airspeed_mps, bank_rad, self.altitude_m)


def _finite_or(
    request: tuple[float, float, float], fallback: tuple[float, float, float]
) -> tuple[tuple[float, float, float], bool]:
    """``request`` with each non-finite component replaced by ``fallback``'s, and whether any was."""
    isfinite = math.isfinite
    v, x, h = request
    if isfinite(v) and isfinite(x) and isfinite(h):
        return request, False
    replaced = (v if isfinite(v) else fallback[0], x if isfinite(x) else fallback[1], h if isfinite(h) else fallback[2])
    return replaced, True


@dataclass(frozen=True)
class Envelope:
    """Limits for one aircraft type.

    stall_airspeed_mps: 1-g stall true airspeed, m/s (0 for an ideal vehicle).
    min_airspeed_mps: lowest commanded airspeed, stall plus margin, m/s.
    max_airspeed_mps: highest commanded airspeed, m/s.
    max_bank_rad: bank limit, rad: a bank command is clamped to it, and it sets the
        turn-rate limit g tan(phi)/v; None for no limit.
    max_climb_rate_mps: vertical speed limit, m/s; None for no limit.
    min_altitude_m, max_altitude_m: altitude command limits above home, m.
    """

    stall_airspeed_mps: float
    min_airspeed_mps: float
    max_airspeed_mps: float
    max_bank_rad: float | None = None
    max_climb_rate_mps: float | None = None
    min_altitude_m: float = -math.inf
    max_altitude_m: float = math.inf

    def __post_init__(self) -> None:
        if not (0.0 <= self.stall_airspeed_mps <= self.min_airspeed_mps < self.max_airspeed_mps):
            raise ValueError(
                "envelope needs 0 <= stall_airspeed_mps <= min_airspeed_mps < max_airspeed_mps, got "
                f"{self.stall_airspeed_mps}, {self.min_airspeed_mps}, {self.max_airspeed_mps}"
            )
        if self.max_bank_rad is not None and not (0.0 < self.max_bank_rad < math.pi / 2):
            raise ValueError(f"max_bank_rad must lie in (0, pi/2), got {self.max_bank_rad}")
        if self.max_climb_rate_mps is not None and not self.max_climb_rate_mps > 0:
            raise ValueError(f"max_climb_rate_mps must be positive, got {self.max_climb_rate_mps}")
        if not self.min_altitude_m < self.max_altitude_m:
            raise ValueError("min_altitude_m must be below max_altitude_m")

    @cached_property
    def _tan_max_bank(self) -> float | None:
        # Computed once per envelope: clamp() runs every tick.
        return None if self.max_bank_rad is None else math.tan(self.max_bank_rad)

    def max_turn_rate_rps(self, airspeed_mps: float) -> float:
        """Coordinated-turn limit g tan(phi_max) / v at ``airspeed_mps`` (inf when unbounded)."""
        if self._tan_max_bank is None:
            return math.inf
        return GRAVITY_MPS2 * self._tan_max_bank / max(airspeed_mps, 1e-9)

    def clamp(
        self,
        airspeed_mps: float,
        turn_rate_rps: float,
        altitude_m: float,
        fallback: tuple[float, float, float],
    ) -> FlownCommand:
        """Fit a request into the envelope.

        A non-finite component is replaced by the matching ``fallback`` value (the
        command flown before), and the replacement is flagged; it is never flown.
        """
        (v, w, h), non_finite = _finite_or((airspeed_mps, turn_rate_rps, altitude_m), fallback)
        v_flown = min(max(v, self.min_airspeed_mps), self.max_airspeed_mps)
        if self._tan_max_bank is None:
            w_flown = w
        else:
            w_max = GRAVITY_MPS2 * self._tan_max_bank / max(v_flown, 1e-9)
            w_flown = min(max(w, -w_max), w_max)
        h_flown = min(max(h, self.min_altitude_m), self.max_altitude_m)
        return FlownCommand(v_flown, w_flown, h_flown, v_flown != v, w_flown != w, h_flown != h, non_finite)

    def clamp_bank(
        self,
        airspeed_mps: float,
        bank_rad: float,
        altitude_m: float,
        fallback: tuple[float, float, float],
    ) -> FlownCommand:
        """Fit a bank-angle request (rad, right wing down positive) into the envelope.

        The bank is clamped to ``max_bank_rad`` (when unbounded, to just inside a right
        angle, where a coordinated turn exists); the flown turn rate is the coordinated
        g tan(phi) / v at the flown airspeed. ``fallback`` is (airspeed, bank, altitude):
        a non-finite component is replaced by it, flagged, and never flown.
        """
        (v, phi, h), non_finite = _finite_or((airspeed_mps, bank_rad, altitude_m), fallback)
        v_flown = min(max(v, self.min_airspeed_mps), self.max_airspeed_mps)
        phi_max = _LEVEL_TURN_BANK_RAD if self.max_bank_rad is None else self.max_bank_rad
        phi_flown = min(max(phi, -phi_max), phi_max)
        h_flown = min(max(h, self.min_altitude_m), self.max_altitude_m)
        w_flown = coordinated_turn_rate_rps(v_flown, phi_flown)
        return FlownCommand(
            v_flown, w_flown, h_flown, v_flown != v, False, h_flown != h, non_finite,
            bank_rad=phi_flown, bank_clamped=phi_flown != phi,
        )


UNBOUNDED_UNICYCLE = Envelope(stall_airspeed_mps=0.0, min_airspeed_mps=0.0, max_airspeed_mps=1e6)


@cache
def _envelope_table() -> dict[str, dict[str, float]]:
    text = resources.files("contract").joinpath("envelopes.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def known_aircraft() -> tuple[str, ...]:
    """Names of the aircraft models with envelope data."""
    return tuple(sorted(_envelope_table()))


def envelope_for(model: str) -> Envelope:
    """The envelope of a JSBSim model named in ``contract/envelopes.toml``."""
    table = _envelope_table()
    if model not in table:
        raise KeyError(f"no envelope data for aircraft {model!r}; known: {', '.join(known_aircraft())}")
    row = table[model]
    return Envelope(
        stall_airspeed_mps=row["stall_airspeed_mps"],
        min_airspeed_mps=row["min_airspeed_mps"],
        max_airspeed_mps=row["max_airspeed_mps"],
        max_bank_rad=math.radians(row["max_bank_deg"]),
        max_climb_rate_mps=row["max_climb_rate_mps"],
        min_altitude_m=row.get("min_altitude_m", -math.inf),
        max_altitude_m=row.get("max_altitude_m", math.inf),
    )


def wingspan_m(model: str) -> float:
    """The wingspan of a JSBSim model named in ``contract/envelopes.toml``, m.

    The unicycle has none: it is the paper's point vehicle (docs/formations.md)."""
    table = _envelope_table()
    if model not in table:
        raise KeyError(f"no wingspan for aircraft {model!r}; known: {', '.join(known_aircraft())}")
    return float(table[model]["wingspan_m"])
