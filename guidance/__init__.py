"""What flies a real fleet: the paper's laws (:mod:`guidance.law`), what they need of a real
aircraft's motion (:mod:`guidance.motion`), mission files (:mod:`guidance.mission`), the
guidance process that reads each autopilot's telemetry and sends it GUIDED commands
(:mod:`guidance.guide`), its autopilot dialects (:mod:`guidance.dialects`) and the
``formation guide`` command (:mod:`guidance.command`).

Imports :mod:`contract`, numpy and pymavlink, never ``sitl``, ``aircraft``, JSBSim or
Rerun (the import contracts in pyproject.toml enforce it): ``pip install formation``
flies real aircraft without the simulator. This file imports nothing, so importing one
law does not load the guidance process.
"""

__all__ = ["command", "dialects", "guide", "law", "mission", "motion"]
