<?xml version="1.0"?>
<!--
  skywalker: a 2 kg, 1.88 m span electric UAV, the airframe ArduPilot's SITL flies for
  ArduPlane by default. Its aerodynamics are the coefficients of ArduPilot's
  libraries/SITL/SIM_Plane.h (commit bf3bb3faedddb1bea604844e1453168ce9515f30, the
  Coefficients struct, "from last_letter skywalker_2013/aerodynamics.yaml") used as
  libraries/SITL/SIM_Plane.cpp (commit fc18e87c09a66c96671cd9d3a4c0d1f0d2406f98) uses them:
  liftCoeff, dragCoeff, getForce, getTorque. What was estimated (inertias, motor,
  propeller, landing gear) and why: docs/aircraft.md, "The skywalker".

  Conventions carried over from SIM_Plane.cpp:
  - The control derivatives multiply the normalised servo deflection (-1..1, SIM_Plane's
    filtered_servo_angle), not radians; the surfaces' full travel is the struct's
    deltaa_max = deltae_max = deltar_max = 0.3491 rad (20 deg), reported as *-pos-rad.
  - SIM_Plane's elevator and rudder are positive nose up and nose right; JSBSim's are
    positive trailing edge down (nose down) and nose left, so both enter with a minus.
  - The aerodynamic forces act 0.15 m behind and 0.05 m above the centre of gravity
    (SIM_Plane's CGOffset {-0.15, 0, -0.05}, body FRD): here the AERORP, so JSBSim adds the
    same r x F to the moments.
  - Forces in body axes from lift and drag rotated by alpha alone, as getForce does.
  - SIM_Plane clamps alpha to alpha_stall +- 0.8 rad before its sigmoid, only to keep a
    float exp() finite; in double precision no clamp is needed (|M (alpha -+ alpha0)| < 180).
  Coefficients SIM_Plane sets to zero (c_lift_q, c_lift_deltae, c_drag_q, c_drag_deltae,
  c_y_p, c_y_r, c_y_deltaa, c_l_0, c_n_0, c_n_deltaa) have no term here.
-->
<fdm_config name="skywalker" version="2.0" release="BETA">

  <fileheader>
    <author> formation </author>
    <description> 2 kg electric UAV from ArduPilot SITL's SIM_Plane coefficients (last_letter skywalker_2013) </description>
    <reference refID="SIM_Plane" author="ArduPilot" title="libraries/SITL/SIM_Plane.h, SIM_Plane.cpp" date="bf3bb3fa, fc18e87c"/>
  </fileheader>

  <metrics>
    <!-- SIM_Plane.h: s = 0.45 m^2, b = 1.88 m, c = 0.24 m -->
    <wingarea unit="M2"> 0.45 </wingarea>
    <wingspan unit="M"> 1.88 </wingspan>
    <chord unit="M"> 0.24 </chord>
    <htailarea unit="M2"> 0.06 </htailarea>
    <htailarm unit="M"> 0.75 </htailarm>
    <vtailarea unit="M2"> 0.03 </vtailarea>
    <vtailarm unit="M"> 0.75 </vtailarm>
    <!-- Structural frame: x aft from the nose, z up. CoL 0.15 m aft of and 0.05 m above
         the CG (SIM_Plane's CGOffset). -->
    <location name="AERORP" unit="M">
      <x> 0.45 </x>
      <y> 0.0 </y>
      <z> 0.05 </z>
    </location>
    <location name="EYEPOINT" unit="M">
      <x> 0.10 </x>
      <y> 0.0 </y>
      <z> 0.05 </z>
    </location>
    <location name="VRP" unit="M">
      <x> 0.30 </x>
      <y> 0.0 </y>
      <z> 0.0 </z>
    </location>
  </metrics>

  <mass_balance>
    <!-- 2 kg (SIM_Plane.cpp: mass = 2.0). SIM_Plane applies its moments as angular
         accelerations (no inertia); these are Roskam's radii of gyration for single-engine
         propeller aircraft (Rx 0.25, Ry 0.38, Rz 0.39) on b = 1.88 m, length 1.2 m:
         I = m (R l / 2)^2 (docs/aircraft.md). -->
    <ixx unit="KG*M2"> 0.110 </ixx>
    <iyy unit="KG*M2"> 0.104 </iyy>
    <izz unit="KG*M2"> 0.180 </izz>
    <ixz unit="KG*M2"> 0.0 </ixz>
    <emptywt unit="KG"> 2.0 </emptywt>
    <location name="CG" unit="M">
      <x> 0.30 </x>
      <y> 0.0 </y>
      <z> 0.0 </z>
    </location>
  </mass_balance>

  <ground_reactions>
    <!-- Tricycle skids sized for 2 kg: about 2 cm static deflection (k = 400 N/m per
         main, 27 lbs/ft), damped near critically. Wing tips and tail are hard points. -->
    <contact type="BOGEY" name="NOSE">
      <location unit="M"> <x> 0.10 </x> <y> 0.0 </y> <z> -0.12 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.05 </rolling_friction>
      <spring_coeff unit="LBS/FT"> 20 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 2 </damping_coeff>
      <max_steer unit="DEG"> 10 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="LEFT_MAIN">
      <location unit="M"> <x> 0.36 </x> <y> -0.15 </y> <z> -0.12 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.05 </rolling_friction>
      <spring_coeff unit="LBS/FT"> 27 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 2.5 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> LEFT </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="RIGHT_MAIN">
      <location unit="M"> <x> 0.36 </x> <y> 0.15 </y> <z> -0.12 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.05 </rolling_friction>
      <spring_coeff unit="LBS/FT"> 27 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 2.5 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> RIGHT </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="STRUCTURE" name="LEFT_WING_TIP">
      <location unit="M"> <x> 0.36 </x> <y> -0.94 </y> <z> 0.02 </z> </location>
      <static_friction> 1.0 </static_friction>
      <dynamic_friction> 1.0 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 100 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 10 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="RIGHT_WING_TIP">
      <location unit="M"> <x> 0.36 </x> <y> 0.94 </y> <z> 0.02 </z> </location>
      <static_friction> 1.0 </static_friction>
      <dynamic_friction> 1.0 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 100 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 10 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="TAIL">
      <location unit="M"> <x> 1.15 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
      <static_friction> 1.0 </static_friction>
      <dynamic_friction> 1.0 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 100 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 10 </damping_coeff>
    </contact>
  </ground_reactions>

  <propulsion>
    <!-- Tractor motor on the CG's line: SIM_Plane's thrust acts along body x through the
         CG (no moment). -->
    <engine file="skywalker_motor">
      <thruster file="skywalker_prop">
        <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
        <orient unit="DEG"> <pitch> 0 </pitch> <roll> 0 </roll> <yaw> 0 </yaw> </orient>
        <sense> 1 </sense>
        <p_factor> 0 </p_factor>
      </thruster>
    </engine>
  </propulsion>

  <flight_control name="skywalker">
    <!-- The motor's cut-off (1: no power whatever the throttle), as a turbine's
         propulsion/cutoff_cmd: how an engine failure reaches an electric motor, which has
         no magnetos. -->
    <property value="0"> propulsion/cutoff_cmd </property>
    <channel name="Throttle">
      <fcs_function name="fcs/throttle-gate-norm">
        <function>
          <product>
            <property> fcs/throttle-cmd-norm </property>
            <difference> <value> 1 </value> <property> propulsion/cutoff_cmd </property> </difference>
          </product>
        </function>
        <clipto> <min> 0 </min> <max> 1 </max> </clipto>
        <output> fcs/throttle-pos-norm </output>
      </fcs_function>
    </channel>
    <!-- Each surface: command plus trim, limited to full travel (normalised), and the
         same in radians (travel 0.3491 rad, SIM_Plane.h deltaX_max). JSBSim's trim
         works the pitch trim; the autopilot zeroes it when it engages. -->
    <channel name="Pitch">
      <summer name="fcs/pitch-trim-sum">
        <input> fcs/elevator-cmd-norm </input>
        <input> fcs/pitch-trim-cmd-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
        <output> fcs/elevator-pos-norm </output>
      </summer>
      <pure_gain name="fcs/elevator-travel-rad">
        <input> fcs/elevator-pos-norm </input>
        <gain> 0.3491 </gain>
        <output> fcs/elevator-pos-rad </output>
      </pure_gain>
    </channel>
    <channel name="Roll">
      <summer name="fcs/roll-trim-sum">
        <input> fcs/aileron-cmd-norm </input>
        <input> fcs/roll-trim-cmd-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
        <output> fcs/left-aileron-pos-norm </output>
        <output> fcs/right-aileron-pos-norm </output>
      </summer>
      <pure_gain name="fcs/aileron-travel-rad">
        <input> fcs/left-aileron-pos-norm </input>
        <gain> 0.3491 </gain>
        <output> fcs/left-aileron-pos-rad </output>
        <output> fcs/right-aileron-pos-rad </output>
      </pure_gain>
    </channel>
    <channel name="Yaw">
      <summer name="fcs/yaw-trim-sum">
        <input> fcs/rudder-cmd-norm </input>
        <input> fcs/yaw-trim-cmd-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
        <output> fcs/rudder-pos-norm </output>
      </summer>
      <pure_gain name="fcs/rudder-travel-rad">
        <input> fcs/rudder-pos-norm </input>
        <gain> 0.3491 </gain>
        <output> fcs/rudder-pos-rad </output>
      </pure_gain>
    </channel>
  </flight_control>

  <aerodynamics>
    <!-- SIM_Plane's elevator and rudder senses (nose up, nose right positive). -->
    <function name="aero/skywalker/elevator-up-norm">
      <product> <value> -1 </value> <property> fcs/elevator-pos-norm </property> </product>
    </function>
    <function name="aero/skywalker/rudder-right-norm">
      <product> <value> -1 </value> <property> fcs/rudder-pos-norm </property> </product>
    </function>

    <!-- liftCoeff: sigmoid blending (M = mcoeff = 50, alpha0 = alpha_stall = 0.4712 rad)
         between the linear lift c_lift_0 + c_lift_a alpha (0.56 + 6.9 alpha) and a flat
         plate's 2 sign(alpha) sin^2(alpha) cos(alpha). -->
    <function name="aero/skywalker/stall-blend">
      <description> sigmoid = (1 + e^-M(a-a0) + e^M(a+a0)) / ((1 + e^-M(a-a0)) (1 + e^M(a+a0))) </description>
      <quotient>
        <sum>
          <value> 1 </value>
          <exp> <product> <value> -50 </value> <difference> <property> aero/alpha-rad </property> <value> 0.4712 </value> </difference> </product> </exp>
          <exp> <product> <value> 50 </value> <sum> <property> aero/alpha-rad </property> <value> 0.4712 </value> </sum> </product> </exp>
        </sum>
        <product>
          <sum>
            <value> 1 </value>
            <exp> <product> <value> -50 </value> <difference> <property> aero/alpha-rad </property> <value> 0.4712 </value> </difference> </product> </exp>
          </sum>
          <sum>
            <value> 1 </value>
            <exp> <product> <value> 50 </value> <sum> <property> aero/alpha-rad </property> <value> 0.4712 </value> </sum> </product> </exp>
          </sum>
        </product>
      </quotient>
    </function>
    <function name="aero/skywalker/linear-lift-coefficient">
      <description> c_lift_0 + c_lift_a alpha </description>
      <sum>
        <value> 0.56 </value>
        <product> <value> 6.9 </value> <property> aero/alpha-rad </property> </product>
      </sum>
    </function>
    <function name="aero/skywalker/lift-coefficient">
      <sum>
        <product>
          <difference> <value> 1 </value> <property> aero/skywalker/stall-blend </property> </difference>
          <property> aero/skywalker/linear-lift-coefficient </property>
        </product>
        <product>
          <property> aero/skywalker/stall-blend </property>
          <value> 2 </value>
          <sin> <property> aero/alpha-rad </property> </sin>
          <abs> <sin> <property> aero/alpha-rad </property> </sin> </abs>
          <cos> <property> aero/alpha-rad </property> </cos>
        </product>
      </sum>
    </function>
    <!-- dragCoeff: c_drag_p + (c_lift_0 + c_lift_a alpha)^2 / (pi oswald AR), c_drag_p 0.0025,
         oswald 0.9, AR = b^2 / s = 7.854: pi oswald AR = 22.207. -->
    <function name="aero/skywalker/drag-coefficient">
      <sum>
        <value> 0.0025 </value>
        <quotient>
          <pow> <property> aero/skywalker/linear-lift-coefficient </property> <value> 2 </value> </pow>
          <value> 22.207 </value>
        </quotient>
      </sum>
    </function>

    <axis name="X">
      <function name="aero/force/X">
        <description> qS (-CD cos(alpha) + CL sin(alpha)) </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <difference>
            <product> <property> aero/skywalker/lift-coefficient </property> <sin> <property> aero/alpha-rad </property> </sin> </product>
            <product> <property> aero/skywalker/drag-coefficient </property> <cos> <property> aero/alpha-rad </property> </cos> </product>
          </difference>
        </product>
      </function>
    </axis>

    <axis name="Y">
      <function name="aero/force/Y">
        <description> qS (c_y_b beta + c_y_deltar rudder), c_y_b -0.98, c_y_deltar -0.2 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <sum>
            <product> <value> -0.98 </value> <property> aero/beta-rad </property> </product>
            <product> <value> -0.2 </value> <property> aero/skywalker/rudder-right-norm </property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="Z">
      <function name="aero/force/Z">
        <description> qS (-CD sin(alpha) - CL cos(alpha)) </description>
        <product>
          <value> -1 </value>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <sum>
            <product> <property> aero/skywalker/drag-coefficient </property> <sin> <property> aero/alpha-rad </property> </sin> </product>
            <product> <property> aero/skywalker/lift-coefficient </property> <cos> <property> aero/alpha-rad </property> </cos> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="ROLL">
      <function name="aero/moment/roll">
        <description> qSb (c_l_b beta + c_l_p p b/2V + c_l_r r b/2V + c_l_deltaa aileron + c_l_deltar rudder): -0.12, -1.0, 0.14, 0.25, -0.037 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <sum>
            <product> <value> -0.12 </value> <property> aero/beta-rad </property> </product>
            <product> <value> -1.0 </value> <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property> </product>
            <product> <value> 0.14 </value> <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property> </product>
            <product> <value> 0.25 </value> <property> fcs/left-aileron-pos-norm </property> </product>
            <product> <value> -0.037 </value> <property> aero/skywalker/rudder-right-norm </property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="PITCH">
      <function name="aero/moment/pitch">
        <description> qSc (c_m_0 + c_m_a alpha + c_m_q q c/2V + c_m_deltae elevator): 0.045, -0.7, -20, 1.0 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/cbarw-ft </property>
          <sum>
            <value> 0.045 </value>
            <product> <value> -0.7 </value> <property> aero/alpha-rad </property> </product>
            <product> <value> -20 </value> <property> aero/ci2vel </property> <property> velocities/q-aero-rad_sec </property> </product>
            <product> <value> 1.0 </value> <property> aero/skywalker/elevator-up-norm </property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="YAW">
      <function name="aero/moment/yaw">
        <description> qSb (c_n_b beta + c_n_p p b/2V + c_n_r r b/2V + c_n_deltar rudder): 0.25, 0.022, -1, 0.1 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <sum>
            <product> <value> 0.25 </value> <property> aero/beta-rad </property> </product>
            <product> <value> 0.022 </value> <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property> </product>
            <product> <value> -1.0 </value> <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property> </product>
            <product> <value> 0.1 </value> <property> aero/skywalker/rudder-right-norm </property> </product>
          </sum>
        </product>
      </function>
    </axis>
  </aerodynamics>

</fdm_config>
