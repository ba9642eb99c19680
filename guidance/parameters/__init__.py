"""ArduPlane parameter files for a mission's aircraft: what each autopilot must hold for the
guidance to fly it as the mission assumes (system id, airspeed and roll limits, stream
rates, link failsafe), under the names of one ArduPlane version, each value with its
source; and ``formation parm``, which writes them. Imports :mod:`guidance.mission` and
:mod:`contract`; never the simulator.
"""

from guidance.parameters.arduplane import (
    NotAnArduPlaneError,
    Parameter,
    ParameterFile,
    flown_by_arduplane,
    parameter_file,
)

__all__ = ["NotAnArduPlaneError", "Parameter", "ParameterFile", "flown_by_arduplane", "parameter_file"]
