"""What the law needs of a real aircraft's motion: its wind and air-relative track
(the unicycle's heading), its turn rate from the measured track, its motion predicted
forward to when a command acts, and the bank angle that flies a turn rate. Pure; imports
:mod:`guidance.law` and :mod:`contract` only.
"""

from guidance.motion.bank import TurnEfficiency, bank_command
from guidance.motion.prediction import predict_motion
from guidance.motion.track import TrackRateEstimator
from guidance.motion.wind import (
    ARDUPILOT_WIND_JUMP_MPS,
    ARDUPILOT_WIND_TIME_CONSTANT_S,
    GUST_BIAS_TIME_CONSTANT_S,
    GustWind,
    WindEstimator,
    WindSource,
    air_track_rad,
    mean_wind,
    wind_from_message,
)

__all__ = [
    "ARDUPILOT_WIND_JUMP_MPS",
    "ARDUPILOT_WIND_TIME_CONSTANT_S",
    "GUST_BIAS_TIME_CONSTANT_S",
    "GustWind",
    "TrackRateEstimator",
    "TurnEfficiency",
    "WindEstimator",
    "WindSource",
    "air_track_rad",
    "bank_command",
    "mean_wind",
    "predict_motion",
    "wind_from_message",
]
