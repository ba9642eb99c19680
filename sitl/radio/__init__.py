"""The radio between each hosted aircraft and the ground, simulated: loss, latency and
jitter per direction and per vehicle, seeded, in simulation time (what a mission says of it
is :mod:`contract.links`). Imports only :mod:`contract`.
"""

from sitl.radio.radio import LinkCounts, Radio, Verdict

__all__ = [
    "LinkCounts",
    "Radio",
    "Verdict",
]
