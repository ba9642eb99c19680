"""Constructed vehicle states for made-up flights, by field name: every field not given
is 0.0, so a state built here keeps its meaning when VehicleState gains a field."""

import dataclasses

from aircraft import VehicleState


def vehicle_state(**values) -> VehicleState:
    """A VehicleState with ``values`` by field name, 0.0 for the rest (``flown`` is required)."""
    names = [f.name for f in dataclasses.fields(VehicleState)]
    unknown = set(values) - set(names)
    if unknown:
        raise TypeError(f"VehicleState has no field {', '.join(sorted(unknown))}")
    return VehicleState(**{name: values.get(name, 0.0) for name in names})
