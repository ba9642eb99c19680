"""A small valid mission as parsed TOML: three c172p in a strict chain, for tests that change one key."""

BASE = {
    "mission": {"name": "t", "duration_s": 100.0},
    "gains": {"k1_mps": 5.0, "k2_rps": 0.2, "saturation": "radial", "length_scale_m": 60.0},
    "leader": {"name": "lead", "segments": [{"duration_s": 100.0, "airspeed_mps": 45.0, "turn_rate_dps": 4.0}]},
    "vehicles": [
        {"name": "lead", "aircraft": "c172p", "altitude_m": 300.0, "airspeed_mps": 45.0},
        {"name": "w1", "aircraft": "c172p", "parent": "lead", "offset_m": [-60.0, 60.0],
         "north_m": -200.0, "altitude_m": 300.0, "airspeed_mps": 45.0},
        {"name": "w2", "aircraft": "c172p", "parent": "w1", "offset_m": [-60.0, 60.0],
         "north_m": -400.0, "altitude_m": 300.0, "airspeed_mps": 45.0},
    ],
}
