<?xml version="1.0"?>
<!--
  Aerosonde small UAV: a JSBSim model of the airframe of Beard & McLain, "Small Unmanned
  Aircraft: Theory and Practice", Princeton University Press, 2012, Appendix E (Table E.2,
  "Aerosonde UAV"), with the force and moment model of chapter 4 (eqs. 4.6-4.19).

  Every published number is used as printed (SI): flightcheck's tests/test_aerosonde.py probes
  this model's forces and moments at chosen alpha, beta, rates and deflections and recovers each
  derivative within 5 %. docs/airframes.md lists the values, the sign conventions and the choices
  that are ours (surface throws, ground contacts, the motor and the propeller inertia).

  Frames (as the book): lift and drag in the stability frame (rotated from body by alpha only;
  JSBSim's frame="STABILITY" axes X|Y|Z, whose X value is the drag, positive aft, and whose Z
  value is the lift, positive up), side force along body y, moments about body x, y, z at the
  centre of gravity (the aerodynamic reference point is the CG, so JSBSim transfers nothing).
  Body axes, alpha, beta and the deflection signs are the same in the book and in JSBSim:
  x forward, y right, z down; beta > 0 with the wind from the right; delta_e > 0 trailing edge
  down (nose down), delta_a > 0 rolls right, delta_r > 0 yaws the nose left.
-->
<fdm_config name="aerosonde" version="2.0" release="BETA"
    xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
    xsi:noNamespaceSchemaLocation="http://jsbsim.sourceforge.net/JSBSim.xsd">

  <fileheader>
    <author> flightcheck </author>
    <filecreationdate> 2026-12-15 </filecreationdate>
    <version> 1.0 </version>
    <description> Aerosonde small UAV from Beard and McLain (2012), Appendix E </description>
    <reference refID="BM2012" author="R. W. Beard, T. W. McLain"
               title="Small Unmanned Aircraft: Theory and Practice, Appendix E and chapter 4"
               date="2012"/>
  </fileheader>

  <!-- Table E.2: S = 0.55 m^2, b = 2.8956 m, c = 0.18994 m -->
  <metrics>
    <wingarea unit="M2"> 0.55 </wingarea>
    <wingspan unit="M"> 2.8956 </wingspan>
    <chord unit="M"> 0.18994 </chord>
    <location name="AERORP" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> -0.3 </x> <y> 0 </y> <z> 0.05 </z> </location>
    <location name="VRP" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </metrics>

  <!-- Table E.2: m = 13.5 kg, Jx = 0.8244, Jy = 1.135, Jz = 1.759, Jxz = 0.1204 kg m^2.
       JSBSim's inertia tensor takes <ixz> as its (x, z) element, which is -Jxz (the book's
       J = [[Jx, 0, -Jxz], [0, Jy, 0], [-Jxz, 0, Jz]]), so <ixz> is -0.1204 (the bundled f16
       writes Stevens and Lewis' Jxz = +982 slug ft^2 the same way: -982). -->
  <mass_balance>
    <ixx unit="KG*M2"> 0.8244 </ixx>
    <iyy unit="KG*M2"> 1.135 </iyy>
    <izz unit="KG*M2"> 1.759 </izz>
    <ixy unit="KG*M2"> 0 </ixy>
    <ixz unit="KG*M2"> -0.1204 </ixz>
    <iyz unit="KG*M2"> 0 </iyz>
    <emptywt unit="KG"> 13.5 </emptywt>
    <location name="CG" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </mass_balance>

  <!-- Ours (not in the book): three skids 0.25 m below the CG, only so that ground contact is
       detected; the model is meant to be flown in the air. -->
  <ground_reactions>
    <contact type="BOGEY" name="NOSE">
      <location unit="M"> <x> -0.5 </x> <y> 0 </y> <z> -0.25 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.05 </rolling_friction>
      <spring_coeff unit="N/M"> 2000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 200 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="LEFT_MAIN">
      <location unit="M"> <x> 0.1 </x> <y> -0.3 </y> <z> -0.25 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.05 </rolling_friction>
      <spring_coeff unit="N/M"> 2000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 200 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="RIGHT_MAIN">
      <location unit="M"> <x> 0.1 </x> <y> 0.3 </y> <z> -0.25 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.05 </rolling_friction>
      <spring_coeff unit="N/M"> 2000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 200 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
  </ground_reactions>

  <!-- The electric motor and the propeller: the quasi-static model of the book's propulsion
       supplement (chapter 4, "propeller thrust and torque", the model of the book's Aerosonde
       simulation). The motor (K_V = K_Q = 60 / (2 pi 145) = 0.065857 V s/rad, i.e. 145 rpm/V;
       R = 0.042 ohm; i0 = 1.5 A) runs on V_in = throttle x 44.4 V (12 cells); the 20 in
       (D = 0.508 m) propeller's torque and thrust coefficients are quadratic in the advance
       ratio J = 2 pi V / (Omega D):
           C_Q(J) = 0.005230 + 0.004970 J - 0.01664 J^2
           C_T(J) = 0.09357 - 0.06044 J - 0.1079 J^2.
       The propeller speed Omega balances motor and propeller torque,
           K_Q ((V_in - K_V Omega) / R - i0) = rho D^5 C_Q(J) Omega^2 / (2 pi)^2,
       a quadratic a Omega^2 + b Omega + c = 0 with
           a = rho D^5 C_Q0 / (2 pi)^2
           b = rho D^4 C_Q1 V / (2 pi) + K_Q K_V / R
           c = rho D^3 C_Q2 V^2 - K_Q V_in / R + K_Q i0,
       and the thrust is T = rho D^4 C_T0 Omega^2 / (2 pi)^2 + rho D^3 C_T1 V Omega / (2 pi)
       + rho D^2 C_T2 V^2, applied along the body x axis through the CG. Ours: Omega and T
       are clipped at 0 (beyond zero thrust, J > 0.69, the fit is extrapolated: a windmilling
       propeller's drag is not modelled), and the propeller's torque is left out, as in
       Table E.2 (k_Tp = 0). The JSBSim engine (Engines/aerosonde_motor.xml) only carries the
       throttle that JSBSim's trim moves.

       The battery is ours too (the book gives no capacity): a 12-cell LiPo of 16 Ah at its
       nominal 44.4 V, 710.4 Wh (2 557 440 J), of which the speed controller lets 80 % be used
       (it cuts the motor with a fifth of the charge left: 568.32 Wh, 2 045 952 J usable). It
       delivers V_in = throttle x 44.4 V whatever its charge (no voltage sag), the motor
       current i = (V_in - K_V Omega) / R (>= 0: no regeneration) and the power V_in i, which
       is summed over the steps flown (simulation/dt is 0 while JSBSim trims or runs an initial
       condition, so neither draws on it). Once the usable energy is spent the motor gets no
       voltage: systems/battery/energy-left-j <= 0 is an empty battery. -->
  <propulsion>
    <engine file="aerosonde_motor">
      <thruster file="direct">
        <location unit="M"> <x> -0.4 </x> <y> 0 </y> <z> 0 </z> </location>
        <orient unit="DEG"> <roll> 0 </roll> <pitch> 0 </pitch> <yaw> 0 </yaw> </orient>
      </thruster>
    </engine>
  </propulsion>

  <system name="aerosonde-propulsion">
    <property value="2557440.0"> systems/battery/capacity-j </property>
    <property value="2045952.0"> systems/battery/usable-energy-j </property>
    <channel name="motor and propeller">
      <!-- the throttle the motor gets: the command while usable energy is left, else none
           (the energy used is the previous step's) -->
      <switch name="systems/propulsion/motor-throttle-norm">
        <default value="0"/>
        <test value="fcs/throttle-pos-norm">
          systems/battery/energy-used-j lt systems/battery/usable-energy-j
        </test>
      </switch>
      <fcs_function name="systems/propulsion/rho-kgm3">
        <function> <product>
          <property> atmosphere/rho-slugs_ft3 </property> <value> 515.3788184 </value>
        </product> </function>
      </fcs_function>
      <fcs_function name="systems/propulsion/airspeed-mps">
        <function> <product>
          <property> velocities/vt-fps </property> <value> 0.3048 </value>
        </product> </function>
      </fcs_function>
      <fcs_function name="systems/propulsion/quad-a">
        <function> <product>
          <property> systems/propulsion/rho-kgm3 </property> <value> 4.481883e-6 </value>
        </product> </function>
      </fcs_function>
      <fcs_function name="systems/propulsion/quad-b">
        <function> <sum>
          <product>
            <property> systems/propulsion/rho-kgm3 </property>
            <property> systems/propulsion/airspeed-mps </property>
            <value> 5.267825e-5 </value>
          </product>
          <value> 0.1032660 </value>
        </sum> </function>
      </fcs_function>
      <fcs_function name="systems/propulsion/quad-c">
        <function> <sum>
          <product>
            <property> systems/propulsion/rho-kgm3 </property>
            <pow> <property> systems/propulsion/airspeed-mps </property> <value> 2 </value> </pow>
            <value> -0.002181446 </value>
          </product>
          <product> <property> systems/propulsion/motor-throttle-norm </property> <value> -69.62049 </value> </product>
          <value> 0.09878583 </value>
        </sum> </function>
      </fcs_function>
      <fcs_function name="systems/propulsion/omega-rad_sec">
        <function> <max>
          <value> 0 </value>
          <quotient>
            <difference>
              <pow>
                <difference>
                  <pow> <property> systems/propulsion/quad-b </property> <value> 2 </value> </pow>
                  <product>
                    <value> 4 </value>
                    <property> systems/propulsion/quad-a </property>
                    <property> systems/propulsion/quad-c </property>
                  </product>
                </difference>
                <value> 0.5 </value>
              </pow>
              <property> systems/propulsion/quad-b </property>
            </difference>
            <product> <value> 2 </value> <property> systems/propulsion/quad-a </property> </product>
          </quotient>
        </max> </function>
      </fcs_function>
      <fcs_function name="systems/propulsion/thrust-n">
        <function> <max>
          <value> 0 </value>
          <product>
            <property> systems/propulsion/rho-kgm3 </property>
            <sum>
              <product>
                <pow> <property> systems/propulsion/omega-rad_sec </property> <value> 2 </value> </pow>
                <value> 1.578453e-4 </value>
              </product>
              <product>
                <property> systems/propulsion/airspeed-mps </property>
                <property> systems/propulsion/omega-rad_sec </property>
                <value> -1.261060e-3 </value>
              </product>
              <product>
                <pow> <property> systems/propulsion/airspeed-mps </property> <value> 2 </value> </pow>
                <value> -0.02784511 </value>
              </product>
            </sum>
          </product>
        </max> </function>
      </fcs_function>
      <fcs_function name="systems/propulsion/thrust-lbs">
        <function> <product>
          <property> systems/propulsion/thrust-n </property> <value> 0.2248089 </value>
        </product> </function>
        <output> external_reactions/propeller/magnitude </output>
      </fcs_function>
    </channel>
    <channel name="battery">
      <fcs_function name="systems/propulsion/motor-voltage-v">
        <function> <product>
          <property> systems/propulsion/motor-throttle-norm </property> <value> 44.4 </value>
        </product> </function>
      </fcs_function>
      <fcs_function name="systems/propulsion/motor-current-a">
        <function> <max>
          <value> 0 </value>
          <quotient>
            <difference>
              <property> systems/propulsion/motor-voltage-v </property>
              <product>
                <property> systems/propulsion/omega-rad_sec </property> <value> 0.06585729 </value>
              </product>
            </difference>
            <value> 0.042 </value>
          </quotient>
        </max> </function>
      </fcs_function>
      <fcs_function name="systems/battery/power-w">
        <function> <product>
          <property> systems/propulsion/motor-voltage-v </property>
          <property> systems/propulsion/motor-current-a </property>
        </product> </function>
      </fcs_function>
      <fcs_function name="systems/battery/energy-used-j">
        <function> <sum>
          <property> systems/battery/energy-used-j </property>
          <product> <property> systems/battery/power-w </property> <property> simulation/dt </property> </product>
        </sum> </function>
      </fcs_function>
      <fcs_function name="systems/battery/energy-left-j">
        <function> <difference>
          <property> systems/battery/usable-energy-j </property>
          <property> systems/battery/energy-used-j </property>
        </difference> </function>
      </fcs_function>
    </channel>
  </system>

  <external_reactions>
    <force name="propeller" frame="BODY" unit="LBS">
      <location unit="M"> <x> -0.4 </x> <y> 0 </y> <z> 0 </z> </location>
      <direction> <x> 1 </x> <y> 0 </y> <z> 0 </z> </direction>
    </force>
  </external_reactions>

  <!-- Surface throws are ours (the book gives none): elevator +-30 deg (the trim at 15 m/s, near
       the stall, needs -21 deg), ailerons and rudder +-25 deg. No actuator dynamics. -->
  <flight_control name="aerosonde">
    <channel name="Pitch">
      <summer name="fcs/pitch-trim-sum">
        <input> fcs/elevator-cmd-norm </input>
        <input> fcs/pitch-trim-cmd-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/elevator-control">
        <input> fcs/pitch-trim-sum </input>
        <range> <min> -0.5236 </min> <max> 0.5236 </max> </range>
        <output> fcs/elevator-pos-rad </output>
      </aerosurface_scale>
    </channel>
    <channel name="Roll">
      <summer name="fcs/roll-trim-sum">
        <input> fcs/aileron-cmd-norm </input>
        <input> fcs/roll-trim-cmd-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/aileron-control">
        <input> fcs/roll-trim-sum </input>
        <range> <min> -0.4363 </min> <max> 0.4363 </max> </range>
        <output> fcs/left-aileron-pos-rad </output>
      </aerosurface_scale>
    </channel>
    <channel name="Yaw">
      <summer name="fcs/yaw-trim-sum">
        <input> fcs/rudder-cmd-norm </input>
        <input> fcs/yaw-trim-cmd-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/rudder-control">
        <input> fcs/yaw-trim-sum </input>
        <range> <min> -0.4363 </min> <max> 0.4363 </max> </range>
        <output> fcs/rudder-pos-rad </output>
      </aerosurface_scale>
    </channel>
  </flight_control>

  <aerodynamics>
    <!-- JSBSim's trim searches alpha within these limits; the lift of eq. 4.9 peaks near
         alpha0 = 0.4712 rad (27 deg), where the flat-plate term takes over. -->
    <alphalimits unit="RAD"> <min> -0.3 </min> <max> 0.45 </max> </alphalimits>

    <!-- the blending function sigma(alpha) of eq. 4.10, M = 50, alpha0 = 0.4712 rad -->
    <function name="aero/function/aerosonde-sigma">
      <description> sigma(alpha), eq. 4.10 </description>
      <quotient>
        <sum>
          <value> 1 </value>
          <exp> <product> <value> -50 </value>
            <difference> <property> aero/alpha-rad </property> <value> 0.4712 </value> </difference>
          </product> </exp>
          <exp> <product> <value> 50 </value>
            <sum> <property> aero/alpha-rad </property> <value> 0.4712 </value> </sum>
          </product> </exp>
        </sum>
        <product>
          <sum>
            <value> 1 </value>
            <exp> <product> <value> -50 </value>
              <difference> <property> aero/alpha-rad </property> <value> 0.4712 </value> </difference>
            </product> </exp>
          </sum>
          <sum>
            <value> 1 </value>
            <exp> <product> <value> 50 </value>
              <sum> <property> aero/alpha-rad </property> <value> 0.4712 </value> </sum>
            </product> </exp>
          </sum>
        </product>
      </quotient>
    </function>

    <!-- Drag, eq. 4.11 with eq. 4.8's terms: CD = C_Dp + (C_L0 + C_La alpha)^2 / (pi e AR),
         C_Dp = 0.0437, e = 0.9, AR = b^2 / S = 15.2445 (pi e AR = 43.1029); C_Dq = 0 and
         C_Dde = 0 (Table E.2), so no terms for them. -->
    <axis name="X" frame="STABILITY">
      <function name="aero/force/drag_alpha">
        <description> Drag, C_D(alpha) of eq. 4.11 </description>
        <product>
          <property> aero/qbar-area </property>
          <sum>
            <value> 0.0437 </value>
            <quotient>
              <pow>
                <sum>
                  <value> 0.28 </value>
                  <product> <value> 3.45 </value> <property> aero/alpha-rad </property> </product>
                </sum>
                <value> 2 </value>
              </pow>
              <value> 43.1029 </value>
            </quotient>
          </sum>
        </product>
      </function>
    </axis>

    <!-- Side force, eq. 4.14: C_Y0 = 0, C_Yb = -0.98, C_Yp = 0, C_Yr = 0, C_Yda = 0,
         C_Ydr = -0.17 -->
    <axis name="Y" frame="STABILITY">
      <function name="aero/force/side_beta">
        <description> Side force due to sideslip, C_Yb = -0.98 </description>
        <product>
          <property> aero/qbar-area </property>
          <property> aero/beta-rad </property>
          <value> -0.98 </value>
        </product>
      </function>
      <function name="aero/force/side_rudder">
        <description> Side force due to rudder, C_Ydr = -0.17 </description>
        <product>
          <property> aero/qbar-area </property>
          <property> fcs/rudder-pos-rad </property>
          <value> -0.17 </value>
        </product>
      </function>
    </axis>

    <!-- Lift, eqs. 4.9-4.10 with eq. 4.6's terms:
           C_L = (1 - sigma) (C_L0 + C_La alpha) + sigma 2 sign(alpha) sin^2(alpha) cos(alpha)
                 + C_Lq c/(2V) q + C_Lde delta_e,
           sigma = (1 + e^(-M (alpha - a0)) + e^(M (alpha + a0)))
                   / ((1 + e^(-M (alpha - a0))) (1 + e^(M (alpha + a0)))),
         C_L0 = 0.28, C_La = 3.45, C_Lq = 0 (no term), C_Lde = -0.36, M = 50, a0 = 0.4712. -->
    <axis name="Z" frame="STABILITY">
      <function name="aero/force/lift_alpha">
        <description> Lift, C_L(alpha) of eq. 4.9 (linear blended into a flat plate) </description>
        <product>
          <property> aero/qbar-area </property>
          <sum>
            <product>
              <difference>
                <value> 1 </value>
                <property> aero/function/aerosonde-sigma </property>
              </difference>
              <sum>
                <value> 0.28 </value>
                <product> <value> 3.45 </value> <property> aero/alpha-rad </property> </product>
              </sum>
            </product>
            <product>
              <property> aero/function/aerosonde-sigma </property>
              <value> 2 </value>
              <sin> <property> aero/alpha-rad </property> </sin>
              <abs> <sin> <property> aero/alpha-rad </property> </sin> </abs>
              <cos> <property> aero/alpha-rad </property> </cos>
            </product>
          </sum>
        </product>
      </function>
      <function name="aero/force/lift_elevator">
        <description> Lift due to elevator, C_Lde = -0.36 </description>
        <product>
          <property> aero/qbar-area </property>
          <property> fcs/elevator-pos-rad </property>
          <value> -0.36 </value>
        </product>
      </function>
    </axis>

    <!-- Rolling moment, eq. 4.15: C_l0 = 0, C_lb = -0.12, C_lp = -0.26, C_lr = 0.14,
         C_lda = 0.08, C_ldr = 0.105 -->
    <axis name="ROLL">
      <function name="aero/moment/roll_beta">
        <description> Roll due to sideslip, C_lb = -0.12 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/bw-ft </property>
          <property> aero/beta-rad </property> <value> -0.12 </value>
        </product>
      </function>
      <function name="aero/moment/roll_p">
        <description> Roll damping, C_lp = -0.26 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property>
          <value> -0.26 </value>
        </product>
      </function>
      <function name="aero/moment/roll_r">
        <description> Roll due to yaw rate, C_lr = 0.14 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property>
          <value> 0.14 </value>
        </product>
      </function>
      <function name="aero/moment/roll_aileron">
        <description> Roll due to aileron, C_lda = 0.08 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/bw-ft </property>
          <property> fcs/left-aileron-pos-rad </property> <value> 0.08 </value>
        </product>
      </function>
      <function name="aero/moment/roll_rudder">
        <description> Roll due to rudder, C_ldr = 0.105 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/bw-ft </property>
          <property> fcs/rudder-pos-rad </property> <value> 0.105 </value>
        </product>
      </function>
    </axis>

    <!-- Pitching moment, eq. 4.7 (linear in alpha): C_m0 = -0.02338, C_ma = -0.38,
         C_mq = -3.6, C_mde = -0.5 -->
    <axis name="PITCH">
      <function name="aero/moment/pitch_basic">
        <description> Pitch at zero alpha, C_m0 = -0.02338 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/cbarw-ft </property>
          <value> -0.02338 </value>
        </product>
      </function>
      <function name="aero/moment/pitch_alpha">
        <description> Pitch due to alpha, C_ma = -0.38 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/cbarw-ft </property>
          <property> aero/alpha-rad </property> <value> -0.38 </value>
        </product>
      </function>
      <function name="aero/moment/pitch_q">
        <description> Pitch damping, C_mq = -3.6 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/cbarw-ft </property>
          <property> aero/ci2vel </property> <property> velocities/q-aero-rad_sec </property>
          <value> -3.6 </value>
        </product>
      </function>
      <function name="aero/moment/pitch_elevator">
        <description> Pitch due to elevator, C_mde = -0.5 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/cbarw-ft </property>
          <property> fcs/elevator-pos-rad </property> <value> -0.5 </value>
        </product>
      </function>
    </axis>

    <!-- Yawing moment, eq. 4.16: C_n0 = 0, C_nb = 0.25, C_np = 0.022, C_nr = -0.35,
         C_nda = 0.06, C_ndr = -0.032 -->
    <axis name="YAW">
      <function name="aero/moment/yaw_beta">
        <description> Yaw due to sideslip (weathercock), C_nb = 0.25 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/bw-ft </property>
          <property> aero/beta-rad </property> <value> 0.25 </value>
        </product>
      </function>
      <function name="aero/moment/yaw_p">
        <description> Yaw due to roll rate, C_np = 0.022 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property>
          <value> 0.022 </value>
        </product>
      </function>
      <function name="aero/moment/yaw_r">
        <description> Yaw damping, C_nr = -0.35 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property>
          <value> -0.35 </value>
        </product>
      </function>
      <function name="aero/moment/yaw_aileron">
        <description> Yaw due to aileron, C_nda = 0.06 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/bw-ft </property>
          <property> fcs/left-aileron-pos-rad </property> <value> 0.06 </value>
        </product>
      </function>
      <function name="aero/moment/yaw_rudder">
        <description> Yaw due to rudder, C_ndr = -0.032 </description>
        <product>
          <property> aero/qbar-area </property> <property> metrics/bw-ft </property>
          <property> fcs/rudder-pos-rad </property> <value> -0.032 </value>
        </product>
      </function>
    </axis>

  </aerodynamics>
</fdm_config>
