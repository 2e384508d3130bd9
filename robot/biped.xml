<!--
  stepsafe biped: a 3D walker with a floating base and 15 actuated joints (21 DOF: 6 of the free
  joint + 15 hinges), like the paper's robot. Written by hand; no downloaded assets.

  Kinematics (why this shape): per leg hip yaw -> roll -> pitch with intersecting axes at the hip
  point, a knee, and ankle pitch -> roll with intersecting axes at the ankle point. With
  intersecting axes the 6-DOF leg inverse kinematics is closed-form and exact (robot/leg_ik.py).
  Waist yaw -> roll -> pitch carries the torso.

  Sizes: thigh 0.38 m, shank 0.38 m, ankle 0.05 m above the sole, hips 0.04 m below and
  +-0.10 m beside the pelvis origin; pelvis at 0.80 m when walking, top of the torso ~1.15 m.
  Mass ~38 kg (pelvis 7, torso 10, each leg 10).
-->
<mujoco model="stepsafe_biped">
  <compiler angle="radian" autolimits="true" inertiafromgeom="true"/>

  <!--
    2 ms step with implicitfast: the position servos' stiffness and damping are integrated
    implicitly, which keeps kp = 3000 stable with stiff contacts; the contact time constant
    (solref 0.005 s) stays above twice the step, as MuJoCo requires for stable contacts. 1 ms
    walks the same (same heading and footstep errors) at half the speed. Pyramidal cone (the
    default) and the Newton solver converge in a few iterations for four-corner box contacts.
  -->
  <option timestep="0.002" integrator="implicitfast" cone="pyramidal" solver="Newton"
          iterations="50" ls_iterations="20"/>

  <default>
    <!--
      armature and damping on every hinge: armature stands for the rotor inertia behind a gear and
      removes the tiny effective inertia of the distal joints (ankles) that would otherwise need a
      smaller timestep; the damping bleeds off servo ringing.
    -->
    <joint type="hinge" armature="0.02" damping="0.5" limited="true"/>
    <!--
      Only the feet (and the pelvis/torso, to detect falls) touch the floor. Contact: solref
      0.005 s time constant, critically damped (stiff but not chattering at 1 ms); solimp 0.9-0.95
      impedance over 1 mm; friction 1.0 so the feet do not slip while turning.
    -->
    <geom contype="0" conaffinity="0" solref="0.005 1" solimp="0.9 0.95 0.001" friction="1.0"
          rgba="0.7 0.7 0.75 1"/>
    <!--
      Built-in position servos: MuJoCo integrates their gains implicitly. Explicit high-gain PD
      torques computed in Python go unstable with contacts; kp = 1000 drooped enough (0.03-0.1
      rad) for this 38 kg robot to rock onto the sole edge and fall within 4 s; kp = 3000 with
      kv = 100 (damping ratio ~0.6 on the leg inertia) walks.
    -->
    <position kp="3000" kv="100" forcerange="-250 250"/>
    <default class="foot">
      <!-- Box feet: mesh feet give oscillating contact forces. contype 2 / conaffinity 0 means
           feet collide with the floor (conaffinity 2) but never with each other. condim 4
           adds torsional friction (0.06 m: torque up to 0.06 N m per N of normal force at each
           contact) for the sole's contact patch, which four corner points alone lack: without
           it the stance foot yaw-slipped during fast long steps (0.145 m per 0.38 s: 45 mrad
           s.d. a step, up to 73 mrad; with 0.03 m 1.2 mrad s.d.). 0.06 m is about what a flat
           rubber sole this size resists (friction 1 times the patch's mean radius, ~0.07 m);
           at 0.03 m the sweeps' rare falls were yaw slips under sustained alternating turns:
           three fall-prone command sequences replayed from 20 starts each, 5 mm / 0.01 rad
           apart, fell in 17 of 60 runs at 0.03 m and in 0 of 60 at 0.06 m (session 9). -->
      <geom type="box" size="0.12 0.065 0.02" contype="2" conaffinity="0" condim="4"
            friction="1.0 0.06 0.0001" rgba="0.2 0.2 0.25 1"/>
    </default>
    <default class="trunk">
      <geom contype="4" conaffinity="0"/>
    </default>
    <default class="link">
      <!-- small bodies between intersecting joints; they carry a little mass so that every body
           has a well-conditioned inertia -->
      <geom type="sphere" size="0.03" rgba="0.4 0.4 0.45 1"/>
    </default>
  </default>

  <!-- offscreen framebuffer for rendered figures (stepsafe paper fig4) -->
  <visual>
    <global offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.85 0.85 0.85" rgb2="0.75 0.75 0.75"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0"/>
  </asset>

  <worldbody>
    <light pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="0" conaffinity="6"
          condim="3"/>

    <body name="pelvis" pos="0 0 0.80">
      <freejoint name="root"/>
      <geom name="pelvis" class="trunk" type="box" size="0.09 0.13 0.05" mass="7" rgba="0.2 0.4 0.7 1"/>

      <body name="waist_yaw_link" pos="0 0 0.06">
        <joint name="waist_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <geom class="link" mass="0.5"/>
        <body name="waist_roll_link">
          <joint name="waist_roll" axis="1 0 0" range="-0.4 0.4"/>
          <geom class="link" mass="0.5"/>
          <body name="torso">
            <joint name="waist_pitch" axis="0 1 0" range="-0.6 0.6"/>
            <geom name="torso" class="trunk" type="box" size="0.08 0.13 0.13" pos="0 0 0.15"
                  mass="9" rgba="0.85 0.45 0.15 1"/>
            <geom name="head" class="trunk" type="sphere" size="0.06" pos="0 0 0.34" mass="1"/>
          </body>
        </body>
      </body>

      <body name="left_hip_yaw_link" pos="0 0.10 -0.04">
        <joint name="left_hip_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <geom class="link" mass="0.5"/>
        <body name="left_hip_roll_link">
          <joint name="left_hip_roll" axis="1 0 0" range="-0.5 0.5"/>
          <geom class="link" mass="0.5"/>
          <body name="left_thigh">
            <joint name="left_hip_pitch" axis="0 1 0" range="-1.8 0.8"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.38" size="0.045" mass="4.5"/>
            <body name="left_shank" pos="0 0 -0.38">
              <joint name="left_knee" axis="0 1 0" range="0 2.3"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.38" size="0.035" mass="3"/>
              <body name="left_ankle_link" pos="0 0 -0.38">
                <joint name="left_ankle_pitch" axis="0 1 0" range="-1.0 1.0"/>
                <geom class="link" size="0.02" mass="0.3"/>
                <body name="left_foot">
                  <joint name="left_ankle_roll" axis="1 0 0" range="-0.5 0.5"/>
                  <geom name="left_foot" class="foot" pos="0.02 0 -0.03" mass="1.2"/>
                  <site name="left_sole" pos="0.02 0 -0.05"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="right_hip_yaw_link" pos="0 -0.10 -0.04">
        <joint name="right_hip_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <geom class="link" mass="0.5"/>
        <body name="right_hip_roll_link">
          <joint name="right_hip_roll" axis="1 0 0" range="-0.5 0.5"/>
          <geom class="link" mass="0.5"/>
          <body name="right_thigh">
            <joint name="right_hip_pitch" axis="0 1 0" range="-1.8 0.8"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.38" size="0.045" mass="4.5"/>
            <body name="right_shank" pos="0 0 -0.38">
              <joint name="right_knee" axis="0 1 0" range="0 2.3"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.38" size="0.035" mass="3"/>
              <body name="right_ankle_link" pos="0 0 -0.38">
                <joint name="right_ankle_pitch" axis="0 1 0" range="-1.0 1.0"/>
                <geom class="link" size="0.02" mass="0.3"/>
                <body name="right_foot">
                  <joint name="right_ankle_roll" axis="1 0 0" range="-0.5 0.5"/>
                  <geom name="right_foot" class="foot" pos="0.02 0 -0.03" mass="1.2"/>
                  <site name="right_sole" pos="0.02 0 -0.05"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- One servo per hinge, in the joint order above (qpos[7:] == ctrl order). The waist carries
       less load, so its force range is lower. -->
  <actuator>
    <position name="waist_yaw" joint="waist_yaw" forcerange="-150 150"/>
    <position name="waist_roll" joint="waist_roll" forcerange="-150 150"/>
    <position name="waist_pitch" joint="waist_pitch" forcerange="-150 150"/>
    <position name="left_hip_yaw" joint="left_hip_yaw"/>
    <position name="left_hip_roll" joint="left_hip_roll"/>
    <position name="left_hip_pitch" joint="left_hip_pitch"/>
    <position name="left_knee" joint="left_knee"/>
    <position name="left_ankle_pitch" joint="left_ankle_pitch"/>
    <position name="left_ankle_roll" joint="left_ankle_roll"/>
    <position name="right_hip_yaw" joint="right_hip_yaw"/>
    <position name="right_hip_roll" joint="right_hip_roll"/>
    <position name="right_hip_pitch" joint="right_hip_pitch"/>
    <position name="right_knee" joint="right_knee"/>
    <position name="right_ankle_pitch" joint="right_ankle_pitch"/>
    <position name="right_ankle_roll" joint="right_ankle_roll"/>
  </actuator>
</mujoco>
