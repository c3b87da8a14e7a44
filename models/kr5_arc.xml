<!--
  KUKA KR5 Arc, six-axis wrist-partitioned arm, for kr5sim.

  Kinematics follow the standard DH table of README.md in this folder exactly
  (T_i = Rz(theta_i) Tz(b_i) Tx(a_i) Rx(alpha_i)): body link<i+1> sits in link<i> at
  pos = (a_i, 0, b_i) with quat = Rx(alpha_i), and every hinge turns about its body's z axis,
  so qpos[i] is theta_i with no offset. The `ee` site carries row 6 (a6 = 0, b6 = tool offset).
  kr5sim reads the DH table, the joint ranges, the link masses and the speed limits from this
  file: it is their one source of truth. See README.md in this folder for sources and limits.
-->
<mujoco model="kr5_arc">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast" timestep="0.002"/>

  <custom>
    <!-- KUKA data sheet maximum joint speeds A1..A6 [deg/s] (as in ROS-Industrial kr5_arc). -->
    <numeric name="max_joint_speed_deg_s" data="154 154 228 343 384 721"/>
  </custom>

  <default>
    <default class="kr5">
      <joint type="hinge" axis="0 0 1" damping="2" actuatorgravcomp="true"/>
      <geom type="capsule" contype="0" conaffinity="0" group="2"/>
      <site group="4" rgba="1 0 0 1" size="0.01"/>
      <!-- Position servo: torque = kp (ctrl - q) - kv qdot, kv from dampratio (critical damping). -->
      <!-- ctrl is not clamped to the joint range: kr5sim feeds velocity and torque feed-forward
           through it (ctrl = q_cmd + (kv/kp) qdot_cmd + tau/kp), which may lead the joint past a
           limit near one; the joint's own range still holds the arm. -->
      <position ctrllimited="false" dampratio="1"/>
      <!-- Drive limits [N m] (models/README.md, "Drive limits"): each joint's total actuator torque
           (servo plus gravity compensation) is limited by its actuatorfrcrange, the servo alone by
           the same forcerange. A2: 2 x its worst static gravity torque with the rated 5 kg (382 N m);
           A1: A2's (same gear ratio, 125); A3: 2 x 94 N m; A4-A6: 2 x the allowable wrist moments of
           a robot of this class (FANUC M-10iA: 15.7, 9.8, 5.9 N m). -->
      <default class="axis_big">
        <!-- A1..A3: armature is the reflected motor inertia through the gearbox [kg m^2]. -->
        <joint armature="1.0" actuatorfrcrange="-764 764"/>
        <position kp="30000" forcerange="-764 764"/>
        <default class="axis3">
          <joint actuatorfrcrange="-188 188"/>
          <position forcerange="-188 188"/>
        </default>
      </default>
      <default class="axis_wrist">
        <joint armature="0.1" actuatorfrcrange="-31.4 31.4"/>
        <position kp="3000" forcerange="-31.4 31.4"/>
        <default class="axis5">
          <joint actuatorfrcrange="-19.6 19.6"/>
          <position forcerange="-19.6 19.6"/>
        </default>
        <default class="axis6">
          <joint actuatorfrcrange="-11.8 11.8"/>
          <position forcerange="-11.8 11.8"/>
        </default>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" material="kuka_orange"/>
      </default>
      <default class="collision">
        <geom contype="1" conaffinity="1" group="3" rgba="0.2 0.6 1 0.3"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="kuka_orange" rgba="1.0 0.40 0.0 1"/>
    <material name="dark_grey" rgba="0.18 0.18 0.2 1"/>
    <material name="steel" rgba="0.6 0.62 0.65 1"/>
  </asset>

  <worldbody>
    <!-- DH frame 0: origin on the floor under axis 1, z up. -->
    <body name="base" childclass="kr5">
      <inertial pos="0 0 0.1" mass="32" diaginertia="0.3659 0.3659 0.5184"/>
      <geom class="visual" type="cylinder" pos="0 0 0.1" size="0.18 0.1" material="dark_grey"/>
      <geom class="collision" type="cylinder" pos="0 0 0.1" size="0.183 0.103"/>

      <body name="link1" gravcomp="1">
        <inertial pos="0.06 0 0.33" mass="38" diaginertia="0.412 0.655 0.671"/>
        <joint name="joint1" class="axis_big" range="-2.705260340591211 2.705260340591211"/>
        <geom class="visual" type="cylinder" fromto="0 0 0.2 0 0 0.3" size="0.16"/>
        <geom class="visual" type="box" pos="0.07 0 0.36" size="0.17 0.12 0.08"/>
        <geom class="visual" type="cylinder" fromto="0.18 -0.14 0.4 0.18 0.14 0.4" size="0.11"/>
        <geom class="visual" type="cylinder" fromto="-0.12 0 0.28 -0.12 0 0.46" size="0.05"
          material="dark_grey"/>
        <geom class="collision" type="cylinder" fromto="0 0 0.197 0 0 0.303" size="0.163"/>
        <geom class="collision" type="box" pos="0.07 0 0.36" size="0.173 0.123 0.083"/>
        <geom class="collision" type="cylinder" fromto="0.18 -0.143 0.4 0.18 0.143 0.4" size="0.113"/>
        <geom class="collision" type="cylinder" fromto="-0.12 0 0.277 -0.12 0 0.463" size="0.053"/>

        <!-- Row 1: b1 = 0.400, a1 = 0.180, alpha1 = +pi/2. -->
        <body name="link2" gravcomp="1" pos="0.18 0 0.4" axisangle="1 0 0 1.5707963267948966">
          <inertial pos="0.3 0 0" mass="26" diaginertia="0.0979 1.104 1.117"/>
          <joint name="joint2" class="axis_big" range="-1.1344640137963142 3.141592653589793"/>
          <geom class="visual" type="box" pos="0.3 0 0.02" size="0.3 0.07 0.06"/>
          <geom class="visual" type="cylinder" fromto="0 0 -0.16 0 0 0.16" size="0.085"
            material="dark_grey"/>
          <geom class="visual" type="cylinder" fromto="0.6 0 -0.1 0.6 0 0.12" size="0.09"/>
          <geom class="collision" type="box" pos="0.3 0 0.02" size="0.303 0.073 0.063"/>
          <geom class="collision" type="cylinder" fromto="0 0 -0.163 0 0 0.163" size="0.088"/>
          <geom class="collision" type="cylinder" fromto="0.6 0 -0.103 0.6 0 0.123" size="0.093"/>

          <!-- Row 2: b2 = 0, a2 = 0.600, alpha2 = 0 (axes 2 and 3 parallel). -->
          <body name="link3" gravcomp="1" pos="0.6 0 0">
            <inertial pos="0.1 0.03 0" mass="20" diaginertia="0.237 0.133 0.237"/>
            <joint name="joint3" class="axis3" range="-1.1868238913561442 1.8325957145940461"/>
            <geom class="visual" type="box" pos="0.12 0.02 0" size="0.1 0.14 0.1"/>
            <geom class="visual" type="cylinder" fromto="0.12 0.16 0 0.12 0.3 0" size="0.055"
              material="dark_grey"/>
            <geom class="collision" type="box" pos="0.12 0.02 0" size="0.103 0.143 0.103"/>
            <geom class="collision" type="cylinder" fromto="0.12 0.157 0 0.12 0.303 0" size="0.058"/>

            <!-- Row 3: b3 = 0, a3 = 0.120, alpha3 = +pi/2 (axis 4 along the forearm). -->
            <body name="link4" gravcomp="1" pos="0.12 0 0" axisangle="1 0 0 1.5707963267948966">
              <inertial pos="0 0 0.35" mass="7" diaginertia="0.1244 0.1244 0.0126"/>
              <joint name="joint4" class="axis_wrist" range="-6.1086523819801535 6.1086523819801535"/>
              <geom class="visual" type="cylinder" fromto="0 0 0.12 0 0 0.52" size="0.055"/>
              <geom class="visual" type="box" pos="0 0 0.535" size="0.05 0.078 0.015"/>
              <geom class="visual" type="box" pos="0 0.066 0.59" size="0.045 0.012 0.055"/>
              <geom class="visual" type="box" pos="0 -0.066 0.59" size="0.045 0.012 0.055"/>
              <geom class="collision" type="cylinder" fromto="0 0 0.117 0 0 0.523" size="0.058"/>
              <geom class="collision" type="box" pos="0 0 0.5825" size="0.053 0.081 0.0655"/>

              <!-- Row 4: b4 = 0.620, a4 = 0, alpha4 = -pi/2. Origin: the wrist centre C. -->
              <body name="link5" gravcomp="1" pos="0 0 0.62" axisangle="1 0 0 -1.5707963267948966">
                <inertial pos="0 0 0" mass="3" diaginertia="0.00649 0.00649 0.00454"/>
                <joint name="joint5" class="axis5" range="-2.2689280275926285 2.2689280275926285"/>
                <geom class="visual" type="cylinder" fromto="0 0 -0.052 0 0 0.052" size="0.05"/>
                <geom class="collision" type="cylinder" fromto="0 0 -0.055 0 0 0.055" size="0.053"/>

                <!-- Row 5: b5 = 0, a5 = 0, alpha5 = +pi/2 (tool axis continues the forearm). -->
                <body name="link6" gravcomp="1" axisangle="1 0 0 1.5707963267948966">
                  <inertial pos="0 0 0.095" mass="1" diaginertia="0.000581 0.000581 0.00101"/>
                  <joint name="joint6" class="axis6" range="-6.1086523819801535 6.1086523819801535"/>
                  <geom class="visual" type="cylinder" fromto="0 0 0.03 0 0 0.09" size="0.035"
                    material="steel"/>
                  <geom class="visual" type="cylinder" fromto="0 0 0.09 0 0 0.115" size="0.045"
                    material="dark_grey"/>
                  <geom class="collision" type="cylinder" fromto="0 0 0.027 0 0 0.093" size="0.038"/>
                  <geom class="collision" type="cylinder" fromto="0 0 0.087 0 0 0.118" size="0.048"/>
                  <site name="wrist_center"/>
                  <!-- Row 6: b6 = tool offset along axis 6 (0 = the paper's point C), a6 = 0. -->
                  <site name="ee" pos="0 0 0" rgba="0 1 0 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="base" body2="link1"/>
    <exclude body1="link1" body2="link2"/>
    <exclude body1="link2" body2="link3"/>
    <exclude body1="link3" body2="link4"/>
    <exclude body1="link4" body2="link5"/>
    <exclude body1="link5" body2="link6"/>
    <exclude body1="link4" body2="link6"/>
  </contact>

  <actuator>
    <position name="joint1" joint="joint1" class="axis_big"/>
    <position name="joint2" joint="joint2" class="axis_big"/>
    <position name="joint3" joint="joint3" class="axis3"/>
    <position name="joint4" joint="joint4" class="axis_wrist"/>
    <position name="joint5" joint="joint5" class="axis5"/>
    <position name="joint6" joint="joint6" class="axis6"/>
  </actuator>

  <!-- What the simulation logs at every physics step (kr5sim.sim reads them by name). The forces
       are each joint's total actuator torque: the servo plus the gravity compensation routed
       through it (actuatorgravcomp), limited together by the joint's actuatorfrcrange. -->
  <sensor>
    <framepos name="ee_pos" objtype="site" objname="ee"/>
    <framequat name="ee_quat" objtype="site" objname="ee"/>
    <jointactuatorfrc name="force1" joint="joint1"/>
    <jointactuatorfrc name="force2" joint="joint2"/>
    <jointactuatorfrc name="force3" joint="joint3"/>
    <jointactuatorfrc name="force4" joint="joint4"/>
    <jointactuatorfrc name="force5" joint="joint5"/>
    <jointactuatorfrc name="force6" joint="joint6"/>
  </sensor>

  <keyframe>
    <!-- KUKA's home: A2 = -90 deg, A3 = +90 deg, i.e. theta = (0, 90, 0, 0, 0, 0) deg. -->
    <key name="home" qpos="0 1.5707963267948966 0 0 0 0"
      ctrl="0 1.5707963267948966 0 0 0 0"/>
  </keyframe>
</mujoco>
