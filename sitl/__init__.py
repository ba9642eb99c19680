"""The simulator: everything that stands in for the aircraft, their autopilots and radios,
and the harness that flies missions against them.

- the bridge: :mod:`sitl.bridge` (the host: tick loop, clocks, transport, signing, faults),
  :mod:`sitl.arduplane` (each aircraft's ArduPlane stand-in), :mod:`sitl.radio` (the
  simulated radio) and :mod:`sitl.records` (what a run leaves, read back);
- the harness: :mod:`sitl.mission` (mission files with the simulator's own checks),
  :mod:`sitl.runs` (mission runs and their summary), :mod:`sitl.inprocess` (a formation
  without MAVLink), :mod:`sitl.viewer` (Rerun), :mod:`sitl.plots`, :mod:`sitl.campaign`
  (Ray) and :mod:`sitl.cli` (the ``formation`` command line).

May import :mod:`guidance`, :mod:`aircraft` and :mod:`contract`; nothing imports it but
its own command line. This file imports nothing.
"""

__all__ = ["arduplane", "bridge", "campaign", "cli", "inprocess", "mission", "plots", "radio", "records", "runs",
           "viewer"]
