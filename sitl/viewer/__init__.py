"""Rerun: the logger that streams a run (a bridge observer, ``logger``), its per-tick
store (``buffer``), where the recording goes and the viewer process (``output``), how it
looks and the default blueprint (``blueprint``), and reading an .rrd back (``reading``).
May import ``guidance``, ``aircraft``, ``sitl.mission``, the run geometry of
``sitl.records.tracks`` and the tick count of ``sitl.bridge.clock``; not ``sitl.wire``.
"""
