"""The MAVLink side: the SITL bridge, the guidance client, clocks, recording and the
``formation`` command line."""
