"""A formation flown in one process, with no MAVLink: vehicles and guidance in one loop,
and the paper's numerical example (Sec. V-A) on it.
"""

from sitl.inprocess.loop import motion_of, simulate

__all__ = [
    "motion_of",
    "simulate",
]
