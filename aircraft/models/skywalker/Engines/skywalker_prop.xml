<?xml version="1.0"?>
<!--
  Fixed-pitch 12 x 5.3 in two-blade propeller of the skywalker model, sized for a 2 kg
  airframe. Its thrust and power coefficients are those of the APC 18x8E table shipped with
  JSBSim 1.3.3 (engine/APC_18x8E.xml, from APC PER3 data at 10000 rpm): coefficients of
  geometrically similar propellers are equal, so a 12 in propeller of the same pitch ratio
  (8/18 = 0.44) has the same C_THRUST(J) and C_POWER(J), Reynolds effects aside (the 18x8E's
  RPM correction tables are left out: they describe its own tip speeds). The last three rows
  extend the table linearly (slope of its last tenth) past zero thrust to zero power, the
  windmilling point of an idle motor, J = 0.63, C_THRUST = -0.007. Sizing: docs/aircraft.md.
-->
<propeller name="skywalker_prop">
  <!-- Blade and rotor, about 3e-4 kg m^2 ((1/12) * 0.025 kg * (0.3048 m)^2 + a rotor's
       1e-4), doubled: JSBSim's trim marches the propeller's speed to a steady state in
       0.5 s steps (FGPropulsion::GetSteadyState), and with 3e-4 that march diverges. -->
  <ixx unit="KG*M2"> 6e-4 </ixx>
  <diameter unit="IN"> 12 </diameter>
  <numblades> 2 </numblades>
  <constspeed> 0 </constspeed>

  <table name="C_THRUST" type="internal">
    <tableData>
        0.0000     0.0836
        0.0202     0.0822
        0.0405     0.0806
        0.0607     0.0789
        0.0809     0.0771
        0.1012     0.0753
        0.1214     0.0732
        0.1416     0.0711
        0.1619     0.0688
        0.1821     0.0665
        0.2023     0.0640
        0.2226     0.0613
        0.2428     0.0586
        0.2630     0.0557
        0.2833     0.0527
        0.3035     0.0496
        0.3237     0.0464
        0.3440     0.0430
        0.3642     0.0397
        0.3844     0.0362
        0.4047     0.0327
        0.4249     0.0291
        0.4451     0.0254
        0.4654     0.0218
        0.4856     0.0181
        0.5058     0.0144
        0.5260     0.0107
        0.5463     0.0071
        0.5665     0.0035
        0.5867    -0.0001
        0.6069    -0.0037
        0.6271    -0.0074
        0.6473    -0.0110
    </tableData>
  </table>

  <table name="C_POWER" type="internal">
    <tableData>
        0.0000     0.0250
        0.0202     0.0253
        0.0405     0.0255
        0.0607     0.0257
        0.0809     0.0258
        0.1012     0.0259
        0.1214     0.0259
        0.1416     0.0259
        0.1619     0.0258
        0.1821     0.0257
        0.2023     0.0254
        0.2226     0.0251
        0.2428     0.0247
        0.2630     0.0242
        0.2833     0.0236
        0.3035     0.0229
        0.3237     0.0222
        0.3440     0.0213
        0.3642     0.0203
        0.3844     0.0192
        0.4047     0.0181
        0.4249     0.0168
        0.4451     0.0155
        0.4654     0.0141
        0.4856     0.0126
        0.5058     0.0110
        0.5260     0.0093
        0.5463     0.0076
        0.5665     0.0058
        0.5867     0.0040
        0.6069     0.0023
        0.6271     0.0006
        0.6473    -0.0012
    </tableData>
  </table>
</propeller>
