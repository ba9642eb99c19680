<?xml version="1.0"?>
<!--
  Inner-loop autopilot of the formation toolkit: flies (true airspeed, air-relative
  track rate or bank angle, altitude) commands. aircraft/jsbsim_loader.py attaches it to
  the model together with the model's feed-forward tables (<model>_feedforward.xml,
  loaded first), so the loops run inside JSBSim and Python only writes the command
  inputs below at the guidance rate. JSBSim units inside: ft, ft/s, rad, s.
  Description: docs/aircraft.md.

  Inputs (written by aircraft/jsbsim_aircraft.py):
    ap/airspeed-cmd-fps    true airspeed command
    ap/airspeed-ramp-fps2  the rate the airspeed command moves on at from its instant
    ap/airspeed-ramp-start-s  that instant (simulation/sim-time-sec when written)
    ap/turn-rate-cmd-rps   air-relative track rate command, positive to the right
    ap/lateral-mode        0: track-rate command; 1: bank-angle hold
    ap/bank-angle-cmd-rad  bank-angle command (lateral-mode 1), right wing down positive
    ap/altitude-cmd-ft     altitude command above sea level (position/h-sl-ft)
    ap/engaged             1 once the aircraft is trimmed; the control channels do not
                           run while it is 0 (trim must see the bare aircraft)
    ap/engine-failed       1 while the engine is failed (its magnetos off): the vertical
                           loop flies the airspeed with pitch alone, as ArduPlane's TECS
                           does with no thrust (TECS::_update_pitch, is_gliding)
  Limits and gains (ap/limit/*, ap/gain/*) are set per aircraft after loading
  (aircraft/autopilot_tuning.py); the values below are placeholders. The integrators
  are preset from the trim through their initial-integrator-value properties.

  Loops (each a feed-forward plus a feedback correction):
    lateral   bank = atan(v omega / g) + PI(track-rate error), or in bank-hold mode the
              bank-angle command itself; limited either way; aileron from bank error (PI)
              with roll-rate damping; rudder nulls sideslip (PI) and damps yaw rate about
              its coordinated-turn value.
    speed     throttle = tables(Ve, h, bank) + k * climb-rate command + k * commanded
              acceleration + PI(airspeed error), the airspeed kept above a stall floor.
    vertical  climb-rate command = k * altitude error, limited, turned into a descent
              (ascent) when the airspeed falls below (rises above) its band, and capped
              near the ground; pitch = alpha_table * cos(phi) + climb angle + PI(climb-rate
              error), limited by an angle-of-attack bound; elevator = table + PI(pitch
              error) with pitch-rate damping.
  Integrators hold while their loop is in a transient (roll rate, airspeed rate, large
  climb or pitch error) or their output is at a limit, so large steps do not wind them up.

  Channel rates at 120 Hz physics: inner attitude loops 60 Hz (execrate 2), outer loops,
  limits and measurements 30 Hz (4), mixture 4 Hz (30); the feed-forward tables 15 Hz.

  Outputs: fcs/aileron-cmd-norm, fcs/rudder-cmd-norm, fcs/throttle-cmd-norm,
  fcs/elevator-cmd-norm (the aircraft's fcs/pitch-trim-cmd-norm is zeroed on engagement),
  fcs/mixture-cmd-norm, simulation/models/FGGroundReactions/enabled.
  Diagnostics: ap/track-rate-rps (measured air-relative track rate), ap/bank-cmd-rad
  (the limited bank command of either mode), ap/bank-limit-rad, ap/climb-rate-cmd-fps,
  ap/pitch-cmd-rad.
-->
<system name="formation-autopilot">

  <property value="0"> ap/engaged </property>
  <property value="0"> ap/airspeed-cmd-fps </property>
  <property value="0"> ap/airspeed-ramp-fps2 </property>
  <property value="0"> ap/airspeed-ramp-start-s </property>
  <property value="0"> ap/turn-rate-cmd-rps </property>
  <property value="0"> ap/lateral-mode </property>
  <property value="0"> ap/bank-angle-cmd-rad </property>
  <property value="0"> ap/altitude-cmd-ft </property>

  <property value="0.785"> ap/limit/max-bank-rad </property>
  <property value="10.0"> ap/limit/max-climb-fps </property>
  <property value="80.0"> ap/limit/bank-reference-fps </property>
  <property value="90.0"> ap/limit/low-speed-eas-fps </property>
  <property value="90.0"> ap/limit/floor-eas-fps </property>
  <property value="200.0"> ap/limit/high-speed-fps </property>
  <property value="0.2"> ap/limit/alpha-protect-rad </property>
  <property value="0.06"> ap/limit/alpha-bank-span-rad </property>
  <property value="-0.17"> ap/limit/gamma-full-bank-rad </property>
  <property value="-0.44"> ap/limit/gamma-zero-bank-rad </property>
  <property value="10.0"> ap/limit/sink-full-bank-fps </property>
  <property value="26.0"> ap/limit/sink-zero-bank-fps </property>
  <property value="0.35"> ap/limit/max-pitch-rad </property>
  <property value="-0.3"> ap/limit/min-pitch-rad </property>
  <property value="0.05"> ap/limit/roll-rate-band-rps </property>
  <property value="0.66"> ap/limit/speed-rate-band-fps2 </property>
  <property value="3.0"> ap/limit/climb-band-fps </property>
  <property value="0.05"> ap/limit/pitch-band-rad </property>

  <property value="0.5"> ap/gain/track-kp </property>
  <property value="0.5"> ap/gain/track-ki </property>
  <property value="2.0"> ap/gain/roll-kp </property>
  <property value="0.5"> ap/gain/roll-ki </property>
  <property value="0.5"> ap/gain/roll-kd </property>
  <property value="1.0"> ap/gain/beta-kp </property>
  <property value="0.5"> ap/gain/beta-ki </property>
  <property value="1.0"> ap/gain/yaw-rate-kp </property>
  <property value="0.015"> ap/gain/speed-kp </property>
  <property value="0.003"> ap/gain/speed-ki </property>
  <property value="0.015"> ap/gain/climb-throttle </property>
  <property value="0.08"> ap/gain/accel-throttle </property>
  <property value="3.0"> ap/limit/max-accel-fps2 </property>
  <property value="0.2"> ap/gain/altitude-kp </property>
  <property value="0.01"> ap/gain/climb-kp </property>
  <property value="0.005"> ap/gain/climb-ki </property>
  <property value="3.0"> ap/gain/pitch-kp </property>
  <property value="1.0"> ap/gain/pitch-ki </property>
  <property value="1.0"> ap/gain/pitch-kd </property>
  <property value="1.0"> ap/gain/speed-protect-kp </property>
  <property value="0"> ap/gain/speed-climb-kp </property>
  <property value="0"> ap/engine-failed </property>
  <property value="0"> ap/gliding </property>
  <property value="4.0"> ap/gain/glide-speed-kp </property>
  <property value="9.0"> ap/limit/glide-ratio </property>
  <property value="0.25"> ap/gain/ground-descent-kp </property>
  <property value="33.0"> ap/limit/ground-floor-ft </property>

  <!-- Integrator hold flags, computed after the integrators that read them. -->
  <property value="0"> ap/track-hold </property>
  <property value="0"> ap/throttle-hold </property>
  <property value="0"> ap/climb-hold </property>
  <property value="0"> ap/climb-rate-cmd-fps </property>
  <property value="0"> ap/roll-hold </property>
  <property value="0"> ap/pitch-hold </property>

  <!-- Constant fuel-air ratio: leaning the mixture with the density ratio keeps the
       engines' power at altitude (full rich, the bundled models cannot hold level
       flight 2000 m above a 500 m home). Runs always, so trim sees it too. -->
  <channel name="ap-mixture" execrate="30">
    <pure_gain name="ap/mixture-cmd-norm">
      <input> atmosphere/sigma </input>
      <gain> 1.0 </gain>
      <clipto>
        <min> 0.5 </min>
        <max> 1.0 </max>
      </clipto>
      <output> fcs/mixture-cmd-norm </output>
    </pure_gain>
  </channel>

  <!-- A restored engine whose propeller has stopped is cranked by its starter until it
       runs (FGPiston starts it above 80 % of idle rpm); a windmilling one restarts by
       itself once its magnetos are on. -->
  <channel name="ap-engine" execute="ap/engaged" execrate="4">
    <!-- Gliding: no thrust, failed or not yet restarted; the loops fly the airspeed with
         pitch until the engine runs again. -->
    <switch name="ap/gliding">
      <default value="0"/>
      <test logic="OR" value="1">
        ap/engine-failed eq 1
        propulsion/engine/set-running eq 0
      </test>
    </switch>
    <switch name="ap/starter-cmd">
      <default value="0"/>
      <test logic="AND" value="1">
        ap/engine-failed eq 0
        propulsion/engine/set-running eq 0
      </test>
      <output> propulsion/starter_cmd </output>
    </switch>
  </channel>

  <!-- Always runs, also before engagement, so its one-step memory is warm when the
       control channels start. -->
  <channel name="ap-measure" execrate="4">
    <!-- Ground acceleration by finite difference of the ground velocity; in a steady
         wind it is also the acceleration of the air-relative velocity. -->
    <pid name="ap/accel-north-fps2">
      <input> velocities/v-north-fps </input>
      <kp> 0 </kp>
      <ki> 0 </ki>
      <kd> 1 </kd>
    </pid>
    <pid name="ap/accel-east-fps2">
      <input> velocities/v-east-fps </input>
      <kp> 0 </kp>
      <ki> 0 </ki>
      <kd> 1 </kd>
    </pid>
    <pid name="ap/airspeed-rate-fps2">
      <input> velocities/vtrue-fps </input>
      <kp> 0 </kp>
      <ki> 0 </ki>
      <kd> 1 </kd>
    </pid>
    <summer name="ap/air-north-fps">
      <input> velocities/v-north-fps </input>
      <input> -atmosphere/total-wind-north-fps </input>
    </summer>
    <summer name="ap/air-east-fps">
      <input> velocities/v-east-fps </input>
      <input> -atmosphere/total-wind-east-fps </input>
    </summer>
    <!-- Rate of the horizontal air-relative track angle, (v_n a_e - v_e a_n) / |v_h|^2.
         Not the yaw rate, which overshoots at bank entry (Dutch roll). -->
    <fcs_function name="ap/track-rate-rps">
      <function>
        <quotient>
          <difference>
            <product>
              <property> ap/air-north-fps </property>
              <property> ap/accel-east-fps2 </property>
            </product>
            <product>
              <property> ap/air-east-fps </property>
              <property> ap/accel-north-fps2 </property>
            </product>
          </difference>
          <max>
            <sum>
              <product>
                <property> ap/air-north-fps </property>
                <property> ap/air-north-fps </property>
              </product>
              <product>
                <property> ap/air-east-fps </property>
                <property> ap/air-east-fps </property>
              </product>
            </sum>
            <value> 1.0 </value>
          </max>
        </quotient>
      </function>
    </fcs_function>
  </channel>

  <!-- Limits and outer-loop commands change slowly: 30 Hz at 120 Hz physics. Runs
       always, so its outputs are current when the inner loops engage. -->
  <channel name="ap-outer" execrate="4">
    <!-- The landing-gear contact model (a fifth of a step's cost) only matters near
         the ground: it runs below 100 ft (30 m) above the terrain, which is always
         reached before contact, even in a 25 m/s dive between two updates. -->
    <switch name="ap/ground-contact-enabled">
      <default value="1"/>
      <test value="0">
        position/h-agl-ft gt 100
      </test>
      <output> simulation/models/FGGroundReactions/enabled </output>
    </switch>

    <!-- Second line of defence behind the envelope clamp: the bank limit, reduced at
         low speed so the load factor 1/cos(phi) stays below (Ve / Ve_ref)^2, Ve_ref being
         the 1-g stall equivalent airspeed times a margin; wings level below Ve_ref. -->
    <fcs_function name="ap/bank-limit-rad">
      <function>
        <product>
        <!-- Wings level as the aircraft sinks ever faster below its climb-rate command,
             from sink-full to sink-zero ft/s: the elevator cannot hold the turn (the
             J3Cub's runs out of authority in steep banks). -->
        <max>
          <value> 0.0 </value>
          <min>
            <value> 1.0 </value>
            <quotient>
              <difference>
                <property> ap/limit/sink-zero-bank-fps </property>
                <difference>
                  <property> ap/climb-rate-cmd-fps </property>
                  <property> velocities/h-dot-fps </property>
                </difference>
              </difference>
              <difference>
                <property> ap/limit/sink-zero-bank-fps </property>
                <property> ap/limit/sink-full-bank-fps </property>
              </difference>
            </quotient>
          </min>
        </max>
        <!-- Wings level as the flight path falls from gamma-full to gamma-zero below
             the horizon: a steep bank with the nose low is a spiral dive, and pulling
             only tightens it. -->
        <max>
          <value> 0.0 </value>
          <min>
            <value> 1.0 </value>
            <quotient>
              <difference>
                <property> flight-path/gamma-rad </property>
                <property> ap/limit/gamma-zero-bank-rad </property>
              </difference>
              <difference>
                <property> ap/limit/gamma-full-bank-rad </property>
                <property> ap/limit/gamma-zero-bank-rad </property>
              </difference>
            </quotient>
          </min>
        </max>
        <!-- Wings level as the angle of attack goes from the protection value to
             alpha-bank-span beyond it: a stalling wing needs its lift vertical. -->
        <max>
          <value> 0.0 </value>
          <min>
            <value> 1.0 </value>
            <quotient>
              <difference>
                <sum>
                  <property> ap/limit/alpha-protect-rad </property>
                  <property> ap/limit/alpha-bank-span-rad </property>
                </sum>
                <property> aero/alpha-rad </property>
              </difference>
              <property> ap/limit/alpha-bank-span-rad </property>
            </quotient>
          </min>
        </max>
        <min>
          <property> ap/limit/max-bank-rad </property>
          <acos>
            <min>
              <value> 1.0 </value>
              <pow>
                <quotient>
                  <property> ap/limit/bank-reference-fps </property>
                  <max>
                    <property> velocities/ve-fps </property>
                    <value> 1.0 </value>
                  </max>
                </quotient>
                <value> 2.0 </value>
              </pow>
            </min>
          </acos>
        </min>
        </product>
      </function>
    </fcs_function>

    <!-- The airspeed flown never goes below a floor in equivalent airspeed: at altitude
         the true stall speed rises above the envelope's sea-level-ish numbers. -->
    <fcs_function name="ap/airspeed-target-fps">
      <function>
        <max>
          <sum>
            <property> ap/airspeed-cmd-fps </property>
            <product>
              <property> ap/airspeed-ramp-fps2 </property>
              <difference>
                <property> simulation/sim-time-sec </property>
                <property> ap/airspeed-ramp-start-s </property>
              </difference>
            </product>
          </sum>
          <quotient>
            <property> ap/limit/floor-eas-fps </property>
            <sqrt> <property> atmosphere/sigma </property> </sqrt>
          </quotient>
        </max>
      </function>
    </fcs_function>

    <!-- In turbulence (ap/gain/speed-climb-kp > 0) a gust's airspeed is flown partly with
         height, as TECS trades speed for height: fast climbs, slow descends. The throttle
         alone cannot follow the gusts (at its stops 8-10 % of the time). -->
    <fcs_function name="ap/climb-rate-request-fps">
      <function>
        <sum>
          <product>
            <property> ap/gain/altitude-kp </property>
            <difference>
              <property> ap/altitude-cmd-ft </property>
              <property> position/h-sl-ft </property>
            </difference>
          </product>
          <product>
            <property> ap/gain/speed-climb-kp </property>
            <difference>
              <property> velocities/vtrue-fps </property>
              <property> ap/airspeed-target-fps </property>
            </difference>
          </product>
        </sum>
      </function>
      <clipto>
        <min> -ap/limit/max-climb-fps </min>
        <max> ap/limit/max-climb-fps </max>
      </clipto>
    </fcs_function>

    <!-- Gliding (ap/gliding, channel ap-engine) no thrust holds the energy: the climb
         rate keeps the airspeed at its target, the sink of a glide-ratio glide at the
         target (feed-forward) plus glide-speed-kp ft/s per ft/s of airspeed error (the
         model's own glide ratio settles the airspeed a little off the target); never a
         climb, since a climb asked of a sinking aircraft levels its wings (bank limit).
         Unbounded otherwise. -->
    <fcs_function name="ap/glide-climb-limit-fps">
      <function>
        <ifthen>
          <eq> <property> ap/gliding </property> <value> 1 </value> </eq>
          <min>
            <value> 0.0 </value>
            <difference>
              <product>
                <property> ap/gain/glide-speed-kp </property>
                <difference>
                  <property> velocities/vtrue-fps </property>
                  <property> ap/airspeed-target-fps </property>
                </difference>
              </product>
              <quotient>
                <property> ap/airspeed-target-fps </property>
                <property> ap/limit/glide-ratio </property>
              </quotient>
            </difference>
          </min>
          <value> 1000000 </value>
        </ifthen>
      </function>
    </fcs_function>

    <!-- Speed protection: below the low-speed threshold (equivalent airspeed, so it
         follows the stall speed with altitude) a climb command becomes a descent that
         trades height for airspeed; above the high-speed threshold, the reverse.
         Ground protection takes precedence over both. -->
    <fcs_function name="ap/climb-rate-cmd-fps">
      <function>
        <max>
          <!-- Near the ground the descent rate shrinks with the height left above
               ground-floor, whatever else is asked: height cannot be traded there. -->
          <product>
            <property> ap/gain/ground-descent-kp </property>
            <difference>
              <property> ap/limit/ground-floor-ft </property>
              <property> position/h-agl-ft </property>
            </difference>
          </product>
          <min>
            <property> ap/climb-rate-request-fps </property>
            <property> ap/glide-climb-limit-fps </property>
            <product>
              <property> ap/gain/speed-protect-kp </property>
              <difference>
                <property> velocities/ve-fps </property>
                <property> ap/limit/low-speed-eas-fps </property>
              </difference>
            </product>
          </min>
          <product>
            <property> ap/gain/speed-protect-kp </property>
            <difference>
              <property> velocities/vtrue-fps </property>
              <property> ap/limit/high-speed-fps </property>
            </difference>
          </product>
        </max>
      </function>
    </fcs_function>
  </channel>

  <!-- Outer loops run at half the physics rate (60 Hz at 120 Hz physics), the inner
       attitude loops and control surfaces at the full rate. -->
  <channel name="ap-bank" execute="ap/engaged" execrate="4">
    <!-- Coordinated level turn: tan(phi) = v omega / g. -->
    <fcs_function name="ap/bank-ff-rad">
      <function>
        <atan>
          <quotient>
            <product>
              <property> velocities/vtrue-fps </property>
              <property> ap/turn-rate-cmd-rps </property>
            </product>
            <value> 32.174 </value>
          </quotient>
        </atan>
      </function>
    </fcs_function>

    <summer name="ap/track-rate-error-rps">
      <input> ap/turn-rate-cmd-rps </input>
      <input> -ap/track-rate-rps </input>
    </summer>

    <pid name="ap/track-rate-correction-rad">
      <input> ap/track-rate-error-rps </input>
      <kp> ap/gain/track-kp </kp>
      <ki> ap/gain/track-ki </ki>
      <kd> 0 </kd>
      <trigger> ap/track-hold </trigger>
      <clipto>
        <min> -0.3 </min>
        <max> 0.3 </max>
      </clipto>
    </pid>

    <summer name="ap/track-bank-request-rad">
      <input> ap/bank-ff-rad </input>
      <input> ap/track-rate-correction-rad </input>
    </summer>

    <!-- Bank-hold mode takes the bank command as it is; both modes share the limit
         below and everything downstream, so a switch changes only the request. -->
    <switch name="ap/bank-request-rad">
      <default value="ap/track-bank-request-rad"/>
      <test value="ap/bank-angle-cmd-rad">
        ap/lateral-mode eq 1
      </test>
    </switch>

    <pure_gain name="ap/bank-cmd-rad">
      <input> ap/bank-request-rad </input>
      <gain> 1.0 </gain>
      <clipto>
        <min> -ap/bank-limit-rad </min>
        <max> ap/bank-limit-rad </max>
      </clipto>
    </pure_gain>

    <!-- The track-rate and aileron integrals wait while the bank is moving: their
         errors then reflect the roll transient, not a model error. Once the roll rate
         settles they integrate whatever the error, so no steady error can outlast them.
         The track-rate integral also waits while the bank command is limited, and in
         bank-hold mode it is held at zero (a negative trigger resets a JSBSim PID): its
         loop is open there, and back in track-rate mode it starts as at engagement. -->
    <fcs_function name="ap/roll-hold">
      <function>
        <gt>
          <abs> <property> velocities/phidot-rad_sec </property> </abs>
          <property> ap/limit/roll-rate-band-rps </property>
        </gt>
      </function>
    </fcs_function>

    <fcs_function name="ap/track-hold">
      <function>
        <ifthen>
          <eq> <property> ap/lateral-mode </property> <value> 1 </value> </eq>
          <value> -1 </value>
          <or>
            <property> ap/roll-hold </property>
            <gt>
              <abs> <property> ap/bank-request-rad </property> </abs>
              <property> ap/bank-limit-rad </property>
            </gt>
          </or>
        </ifthen>
      </function>
    </fcs_function>
  </channel>

  <channel name="ap-lateral" execute="ap/engaged" execrate="2">
    <summer name="ap/bank-error-rad">
      <input> ap/bank-cmd-rad </input>
      <input> -attitude/phi-rad </input>
    </summer>

    <!-- Aileron: PI on bank error, damping on the Euler roll rate (zero in a steady
         turn, unlike the body rate p). The integral trims out engine torque. -->
    <pid name="ap/aileron-cmd-norm">
      <input> ap/bank-error-rad </input>
      <kp> ap/gain/roll-kp </kp>
      <ki> ap/gain/roll-ki </ki>
      <kd> -ap/gain/roll-kd </kd>
      <pvdot> velocities/phidot-rad_sec </pvdot>
      <trigger> ap/roll-hold </trigger>
      <clipto>
        <min> -1 </min>
        <max> 1 </max>
      </clipto>
      <output> fcs/aileron-cmd-norm </output>
    </pid>

    <pid name="ap/rudder-beta-norm">
      <input> aero/beta-rad </input>
      <kp> -ap/gain/beta-kp </kp>
      <ki> -ap/gain/beta-ki </ki>
      <kd> 0 </kd>
      <clipto>
        <min> -0.5 </min>
        <max> 0.5 </max>
      </clipto>
    </pid>

    <!-- Rudder: null the sideslip (above) and damp the yaw rate about its
         coordinated-turn value g sin(phi) cos(theta) / v. Positive rudder yaws the nose
         left. -->
    <fcs_function name="ap/rudder-cmd-norm">
      <function>
        <sum>
          <property> ap/rudder-beta-norm </property>
          <product>
            <property> ap/gain/yaw-rate-kp </property>
            <difference>
              <property> velocities/r-rad_sec </property>
              <quotient>
                <product>
                  <value> 32.174 </value>
                  <sin> <property> attitude/phi-rad </property> </sin>
                  <cos> <property> attitude/theta-rad </property> </cos>
                </product>
                <max>
                  <property> velocities/vtrue-fps </property>
                  <value> 1.0 </value>
                </max>
              </quotient>
            </difference>
          </product>
        </sum>
      </function>
      <clipto>
        <min> -1 </min>
        <max> 1 </max>
      </clipto>
      <output> fcs/rudder-cmd-norm </output>
    </fcs_function>
  </channel>

  <channel name="ap-pitch" execute="ap/engaged" execrate="4">

    <summer name="ap/climb-rate-error-fps">
      <input> ap/climb-rate-cmd-fps </input>
      <input> -velocities/h-dot-fps </input>
    </summer>

    <pid name="ap/pitch-correction-rad">
      <input> ap/climb-rate-error-fps </input>
      <kp> ap/gain/climb-kp </kp>
      <ki> ap/gain/climb-ki </ki>
      <kd> 0 </kd>
      <trigger> ap/climb-hold </trigger>
      <clipto>
        <min> -0.3 </min>
        <max> 0.3 </max>
      </clipto>
    </pid>

    <!-- Level-flight pitch in a turn is alpha cos(phi); a climb adds its path angle. -->
    <fcs_function name="ap/pitch-request-rad">
      <function>
        <sum>
          <product>
            <property> ap/ff/alpha-rad </property>
            <cos> <property> attitude/phi-rad </property> </cos>
          </product>
          <quotient>
            <property> ap/climb-rate-cmd-fps </property>
            <max>
              <property> velocities/vtrue-fps </property>
              <value> 1.0 </value>
            </max>
          </quotient>
          <property> ap/pitch-correction-rad </property>
        </sum>
      </function>
    </fcs_function>

    <!-- Angle-of-attack protection: no pitch command above the attitude that would put
         the wing at alpha-protect on the present flight path (the attitude change that
         raises alpha is divided by cos(phi) in a bank). Takes precedence over the
         minimum pitch, so a stalled wing is always unloaded. -->
    <fcs_function name="ap/alpha-pitch-max-rad">
      <function>
        <sum>
          <property> attitude/theta-rad </property>
          <product>
            <difference>
              <property> ap/limit/alpha-protect-rad </property>
              <property> aero/alpha-rad </property>
            </difference>
            <cos> <property> attitude/phi-rad </property> </cos>
          </product>
        </sum>
      </function>
    </fcs_function>

    <fcs_function name="ap/pitch-cmd-rad">
      <function>
        <min>
          <property> ap/alpha-pitch-max-rad </property>
          <max>
            <property> ap/limit/min-pitch-rad </property>
            <min>
              <property> ap/limit/max-pitch-rad </property>
              <property> ap/pitch-request-rad </property>
            </min>
          </max>
        </min>
      </function>
    </fcs_function>

    <fcs_function name="ap/climb-hold">
      <function>
        <or>
          <gt>
            <abs> <property> ap/climb-rate-error-fps </property> </abs>
            <property> ap/limit/climb-band-fps </property>
          </gt>
          <gt> <property> ap/pitch-request-rad </property> <property> ap/limit/max-pitch-rad </property> </gt>
          <gt> <property> ap/pitch-request-rad </property> <property> ap/alpha-pitch-max-rad </property> </gt>
          <lt> <property> ap/pitch-request-rad </property> <property> ap/limit/min-pitch-rad </property> </lt>
        </or>
      </function>
    </fcs_function>

    <fcs_function name="ap/pitch-hold">
      <function>
        <gt>
          <abs> <difference> <property> ap/pitch-cmd-rad </property> <property> attitude/theta-rad </property> </difference> </abs>
          <property> ap/limit/pitch-band-rad </property>
        </gt>
      </function>
    </fcs_function>
  </channel>

  <channel name="ap-vertical" execute="ap/engaged" execrate="2">
    <summer name="ap/pitch-error-rad">
      <input> ap/pitch-cmd-rad </input>
      <input> -attitude/theta-rad </input>
    </summer>

    <!-- Positive elevator pitches the nose down, hence the signs. -->
    <pid name="ap/elevator-correction-norm">
      <input> ap/pitch-error-rad </input>
      <kp> -ap/gain/pitch-kp </kp>
      <ki> -ap/gain/pitch-ki </ki>
      <kd> ap/gain/pitch-kd </kd>
      <pvdot> velocities/thetadot-rad_sec </pvdot>
      <trigger> ap/pitch-hold </trigger>
    </pid>

    <summer name="ap/elevator-cmd-norm">
      <input> ap/ff/elevator-norm </input>
      <input> ap/elevator-correction-norm </input>
      <clipto>
        <min> -1 </min>
        <max> 1 </max>
      </clipto>
      <output> fcs/elevator-cmd-norm </output>
    </summer>
  </channel>

  <channel name="ap-speed" execute="ap/engaged" execrate="4">

    <!-- The rate of the airspeed command fed forward: the thrust an acceleration takes,
         so a ramp is flown without lag. A ramp the command carries (its autopilot slews
         the target, ap/airspeed-ramp-fps2) goes straight through; what is left of the
         target's rate (steps: commands sent at once, 10-20 Hz) is smoothed over a second. -->
    <pid name="ap/airspeed-cmd-rate-raw-fps2">
      <input> ap/airspeed-target-fps </input>
      <kp> 0 </kp>
      <ki> 0 </ki>
      <kd> 1 </kd>
    </pid>
    <summer name="ap/airspeed-step-rate-fps2">
      <input> ap/airspeed-cmd-rate-raw-fps2 </input>
      <input> -ap/airspeed-ramp-fps2 </input>
    </summer>
    <lag_filter name="ap/airspeed-step-rate-smooth-fps2">
      <input> ap/airspeed-step-rate-fps2 </input>
      <c1> 1.0 </c1>
      <clipto>
        <min> -ap/limit/max-accel-fps2 </min>
        <max> ap/limit/max-accel-fps2 </max>
      </clipto>
    </lag_filter>
    <summer name="ap/airspeed-cmd-rate-fps2">
      <input> ap/airspeed-step-rate-smooth-fps2 </input>
      <input> ap/airspeed-ramp-fps2 </input>
      <clipto>
        <min> -ap/limit/max-accel-fps2 </min>
        <max> ap/limit/max-accel-fps2 </max>
      </clipto>
    </summer>

    <summer name="ap/airspeed-error-fps">
      <input> ap/airspeed-target-fps </input>
      <input> -velocities/vtrue-fps </input>
    </summer>

    <pid name="ap/throttle-correction-norm">
      <input> ap/airspeed-error-fps </input>
      <kp> ap/gain/speed-kp </kp>
      <ki> ap/gain/speed-ki </ki>
      <kd> 0 </kd>
      <trigger> ap/throttle-hold </trigger>
    </pid>

    <fcs_function name="ap/throttle-request-norm">
      <function>
        <sum>
          <property> ap/ff/throttle-norm </property>
          <product>
            <property> ap/gain/climb-throttle </property>
            <property> ap/climb-rate-cmd-fps </property>
          </product>
          <product>
            <property> ap/gain/accel-throttle </property>
            <property> ap/airspeed-cmd-rate-fps2 </property>
          </product>
          <property> ap/throttle-correction-norm </property>
        </sum>
      </function>
    </fcs_function>

    <!-- Hold the integral while the airspeed changes faster than its command's ramp
         explains (a step response, not a model error) and while the throttle is at a
         stop with the error pushing further into it. A tracked ramp integrates, and once
         the airspeed settles it integrates whatever the error, so no steady error can
         outlast it. -->
    <fcs_function name="ap/throttle-hold">
      <function>
        <or>
          <eq> <property> ap/gliding </property> <value> 1 </value> </eq>
          <gt>
            <abs>
              <difference>
                <property> ap/airspeed-rate-fps2 </property>
                <property> ap/airspeed-ramp-fps2 </property>
              </difference>
            </abs>
            <property> ap/limit/speed-rate-band-fps2 </property>
          </gt>
          <and>
            <gt> <property> ap/throttle-request-norm </property> <value> 1.0 </value> </gt>
            <gt> <property> ap/airspeed-error-fps </property> <value> 0.0 </value> </gt>
          </and>
          <and>
            <lt> <property> ap/throttle-request-norm </property> <value> 0.0 </value> </lt>
            <lt> <property> ap/airspeed-error-fps </property> <value> 0.0 </value> </lt>
          </and>
        </or>
      </function>
    </fcs_function>

    <!-- Gliding, the throttle asks for all the power there is while the
         aircraft is below its altitude command (ArduPlane's VFR_HUD reports this demand),
         and its integral holds (above), so a restarted engine resumes where it was. -->
    <switch name="ap/throttle-demand-norm">
      <default value="ap/throttle-request-norm"/>
      <test logic="AND" value="1">
        ap/gliding eq 1
        ap/altitude-cmd-ft gt position/h-sl-ft
      </test>
    </switch>

    <pure_gain name="ap/throttle-cmd-norm">
      <input> ap/throttle-demand-norm </input>
      <gain> 1.0 </gain>
      <clipto>
        <min> 0 </min>
        <max> 1 </max>
      </clipto>
      <output> fcs/throttle-cmd-norm </output>
    </pure_gain>
  </channel>
</system>
