"""Vehicles that fly (airspeed, turn rate, altitude) commands: the ideal unicycle and
JSBSim fixed-wing aircraft behind one interface (:mod:`aircraft.vehicle`)."""
