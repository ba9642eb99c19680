"""Build a mission's vehicles: unicycles or trimmed JSBSim aircraft, in system-id order,
each in the mission's air: the steady wind, the turbulence and the gusts that hit it.

Each aircraft draws its own turbulence: its random stream is seeded with
:func:`turbulence_seed` (the mission's ``[wind] seed`` and its MAVLink system id), so two
aircraft never fly the same turbulence and a run repeats bit for bit.
"""

from __future__ import annotations

from aircraft import MAX_SEED, JSBSimAircraft, Unicycle, Vehicle
from guidance.mission import UNICYCLE, Mission, WindSpec

SEEDS_PER_MISSION_SEED = 256  # above the largest MAVLink system id (254)


def turbulence_seed(mission_seed: int, system_id: int, independent: bool = True) -> int:
    """The turbulence seed of MAVLink system ``system_id``. Independent: mission_seed * 256
    + system_id, reduced into JSBSim's seed range, distinct for every aircraft of a
    mission. Shared (one turbulent air mass): the mission's seed for every aircraft, so
    they meet the same gust sequence, each through its own airspeed's Dryden filter."""
    if not independent:
        return mission_seed % (MAX_SEED + 1)
    return (mission_seed * SEEDS_PER_MISSION_SEED + system_id) % (MAX_SEED + 1)


def apply_air(vehicle: Vehicle, wind: WindSpec, system_id: int) -> None:
    """Give ``vehicle`` (MAVLink system ``system_id``) the mission's wind, turbulence and gusts."""
    vehicle.set_wind(*wind.ne_mps)
    vehicle.set_turbulence(wind.turbulence, turbulence_seed(wind.seed, system_id, wind.independent_turbulence))
    for mission_gust in wind.gusts:
        if mission_gust.hits(vehicle.name):
            vehicle.schedule_gust(mission_gust.gust)


def build_vehicles(mission: Mission) -> list[Vehicle]:
    """One vehicle per flown mission vehicle (index i is MAVLink system i + 1), its air
    (:func:`apply_air`) set after trim."""
    vehicles: list[Vehicle] = []
    dt_s = 1.0 / mission.rates.physics_hz
    home = mission.home_point
    try:
        for spec in mission.vehicles:
            if spec.aircraft == UNICYCLE:
                vehicle: Vehicle = Unicycle(
                    spec.name, spec.north_m, spec.east_m, spec.heading_rad, spec.airspeed_mps,
                    spec.altitude_m, spec.envelope, physics_dt_s=dt_s,
                )
            else:
                vehicle = JSBSimAircraft(
                    spec.name, spec.aircraft, spec.north_m, spec.east_m, spec.heading_rad, spec.airspeed_mps,
                    spec.altitude_m, physics_hz=mission.rates.physics_hz,
                    home_lat_deg=home.lat_deg, home_lon_deg=home.lon_deg, home_alt_m=home.alt_m, envelope=spec.envelope,
                )
            vehicles.append(vehicle)
            apply_air(vehicle, mission.wind, mission.system_id(spec.name))
    except BaseException:
        for v in vehicles:
            v.close()
        raise
    return vehicles
