<?xml version="1.0"?>
<!--
  Electric motor of the skywalker model: shaft power in proportion to the throttle
  (JSBSim's FGElectric). 450 W at full throttle turn the 12 in propeller at about
  10,700 rpm statically for 28 N of thrust, the full-throttle thrust of ArduPilot SITL's
  plane, m g / hover_throttle = 2 kg * 9.81 / 0.7 (libraries/SITL/SIM_Plane.cpp and .h).
  Sizing: docs/aircraft.md.
-->
<electric_engine name="skywalker_motor">
  <power unit="WATTS"> 450.0 </power>
</electric_engine>
