"""Mission files: the schema, reading and checking a TOML file, building its vehicles.

A loaded :class:`~sitl.mission.schema.Mission` is validated data, nothing else. May
import ``guidance``, ``aircraft``, ``sitl.bridge.clock`` and the link and fault settings of
``sitl.bridge.radio`` and ``sitl.bridge.faults``; no MAVLink.
"""
