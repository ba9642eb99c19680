"""Drills: what a hostile network does to the bridge and the guidance (docs/mavlink.md)."""
