<mujoco model="quadruped">
  <!--
  A quadruped driven by 16 pull-only muscles: legs LF, RF, LH, RH (left/right fore/hind),
  each the hexapod's leg (models/hexapod.xml, models/generate.py) with one change, the foot.
  Written by hand in the hexapod's layout and naming (<leg>_lift, <leg>_swing hinges,
  <leg>_foot touch sensors, tendons and actuators <leg>_up/down/fwd/back, a free-joint
  torso, the numeric body_length_m), so experiments need no body: section.

  Body: the hexapod's torso (box 240 x 120 x 40 mm, 0.6 kg), hips on its edges at
  x = +-90 mm (where the hexapod's front and hind legs sit); total mass 0.868 kg.
  Leg: coxa with hinge <leg>_swing about the vertical (positive = foot forward), femur 20 mm
  further out with hinge <leg>_lift about the long axis (positive = foot up), one rigid link
  50 mm out and 70 mm down, ranges +-30 deg; the same four muscles and actuators as the
  hexapod's (K_s, gamma and F_max come from the experiment).

  Foot: a sole, not a point. Each foot is a capsule of radius 10 mm whose axis runs fore-aft
  (x) over +-35 mm, so the foot is 90 mm long and 20 mm wide (the hexapod has a 10 mm
  sphere); its touch site is the same capsule, 12.5 mm thick. The lift hinge turns about x
  and the swing hinge about z, so the sole stays horizontal in every pose.
  Why: a leg has no joint about the pitch axis, and on point feet a trotting quadruped
  stands on one diagonal pair, a line through its centre of mass, with nothing to hold its
  pitch: with the hexapod's 10 mm sphere feet the torso rocks back onto the hind legs and
  the hind feet drag or chatter while the fore feet trot. A fore-aft sole gives every
  stance foot a moment arm against pitch, and the trot emerges. The README's "A quadruped"
  gives the measured trot, its controls and the effect of the sole's length (make results;
  tests/test_quadruped.py checks the point-foot failure).
  Variants tried while designing this model, not re-measured by a make target: a sole
  across the body, soles on the fore or the hind feet only, and on point feet other foot
  sizes, friction, centre-of-mass positions and a grid of inter-leg couplings: none gave a
  trot with every leg locked. No support, runner or skid is needed: the legs alone carry
  and move the body.
  -->
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <size memory="4M"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.5 0.5 0.5"/>
  </visual>
  <custom>
    <numeric name="body_length_m" data="0.24"/>
  </custom>
  <default>
    <joint type="hinge" armature="5e-4" damping="0.01"/>
    <geom friction="1 0.005 0.0001" condim="3"/>
    <site size="0.003" rgba="0.9 0.2 0.2 1"/>
    <tendon width="0.0015" rgba="0.85 0.25 0.25 1"/>
    <general biastype="affine" ctrllimited="false" forcelimited="true"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.25 0.3 0.35" rgb2="0.35 0.4 0.45"/>
    <material name="grid" texture="grid" texrepeat="20 20" reflectance="0.05"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 2" dir="0 0 -1" diffuse="0.8 0.8 0.8" directional="true"/>
    <geom name="floor" type="plane" size="5 5 0.05" material="grid"/>
    <body name="torso" pos="0 0 0.09">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="0.25 -0.55 0.3"
              xyaxes="0.91 0.41 0 -0.15 0.34 0.93"/>
      <camera name="side" mode="trackcom" pos="0 -0.7 0.05" xyaxes="1 0 0 0 0 1"/>
      <geom name="torso_geom" type="box" size="0.12 0.06 0.02" mass="0.6"
            rgba="0.8 0.6 0.3 1"/>
      <site name="torso_imu" pos="0 0 0"/>
      <!-- torso-side sites of the swing muscles, 30 mm ahead of / behind each hip -->
      <site name="LF_fwd_origin" pos="0.12 0.06 0"/>
      <site name="LF_back_origin" pos="0.06 0.06 0"/>
      <site name="RF_fwd_origin" pos="0.12 -0.06 0"/>
      <site name="RF_back_origin" pos="0.06 -0.06 0"/>
      <site name="LH_fwd_origin" pos="-0.06 0.06 0"/>
      <site name="LH_back_origin" pos="-0.12 0.06 0"/>
      <site name="RH_fwd_origin" pos="-0.06 -0.06 0"/>
      <site name="RH_back_origin" pos="-0.12 -0.06 0"/>
      <!-- legs: the hexapod's (left side; the right is its mirror image), fore-aft sole feet -->
      <body name="LF_coxa" pos="0.09 0.06 0">
        <joint name="LF_swing" axis="0 0 -1" range="-30 30"/>
        <geom name="LF_coxa_geom" type="capsule" fromto="0 0 0 0 0.02 0" size="0.008"
              mass="0.01" contype="0" conaffinity="0" rgba="0.4 0.4 0.45 1"/>
        <site name="LF_fwd_insertion" pos="0 0.02 0"/>
        <site name="LF_back_insertion" pos="0 0.02 0"/>
        <site name="LF_up_origin" pos="0 0.02 0.03"/>
        <site name="LF_down_origin" pos="0 0.02 -0.03"/>
        <geom name="LF_strut_geom" type="capsule" fromto="0 0.02 -0.03 0 0.02 0.03"
              size="0.003" mass="0.002" contype="0" conaffinity="0" rgba="0.4 0.4 0.45 1"/>
        <body name="LF_femur" pos="0 0.02 0">
          <joint name="LF_lift" axis="1 0 0" range="-30 30"/>
          <geom name="LF_femur_geom" type="capsule" fromto="0 0 0 0 0.05 -0.07"
                size="0.007" mass="0.05" rgba="0.3 0.5 0.8 1"/>
          <geom name="LF_foot_geom" type="capsule" fromto="-0.035 0.05 -0.07 0.035 0.05 -0.07"
                size="0.01" mass="0.005" rgba="0.2 0.2 0.2 1"/>
          <site name="LF_up_insertion" pos="0 0.025 0"/>
          <site name="LF_down_insertion" pos="0 0.025 0"/>
          <site name="LF_foot_site" type="capsule" fromto="-0.035 0.05 -0.07 0.035 0.05 -0.07"
                size="0.0125" rgba="0 0 0 0"/>
        </body>
      </body>
      <body name="RF_coxa" pos="0.09 -0.06 0">
        <joint name="RF_swing" axis="0 0 1" range="-30 30"/>
        <geom name="RF_coxa_geom" type="capsule" fromto="0 0 0 0 -0.02 0" size="0.008"
              mass="0.01" contype="0" conaffinity="0" rgba="0.4 0.4 0.45 1"/>
        <site name="RF_fwd_insertion" pos="0 -0.02 0"/>
        <site name="RF_back_insertion" pos="0 -0.02 0"/>
        <site name="RF_up_origin" pos="0 -0.02 0.03"/>
        <site name="RF_down_origin" pos="0 -0.02 -0.03"/>
        <geom name="RF_strut_geom" type="capsule" fromto="0 -0.02 -0.03 0 -0.02 0.03"
              size="0.003" mass="0.002" contype="0" conaffinity="0" rgba="0.4 0.4 0.45 1"/>
        <body name="RF_femur" pos="0 -0.02 0">
          <joint name="RF_lift" axis="-1 0 0" range="-30 30"/>
          <geom name="RF_femur_geom" type="capsule" fromto="0 0 0 0 -0.05 -0.07"
                size="0.007" mass="0.05" rgba="0.3 0.5 0.8 1"/>
          <geom name="RF_foot_geom" type="capsule" fromto="-0.035 -0.05 -0.07 0.035 -0.05 -0.07"
                size="0.01" mass="0.005" rgba="0.2 0.2 0.2 1"/>
          <site name="RF_up_insertion" pos="0 -0.025 0"/>
          <site name="RF_down_insertion" pos="0 -0.025 0"/>
          <site name="RF_foot_site" type="capsule" fromto="-0.035 -0.05 -0.07 0.035 -0.05 -0.07"
                size="0.0125" rgba="0 0 0 0"/>
        </body>
      </body>
      <body name="LH_coxa" pos="-0.09 0.06 0">
        <joint name="LH_swing" axis="0 0 -1" range="-30 30"/>
        <geom name="LH_coxa_geom" type="capsule" fromto="0 0 0 0 0.02 0" size="0.008"
              mass="0.01" contype="0" conaffinity="0" rgba="0.4 0.4 0.45 1"/>
        <site name="LH_fwd_insertion" pos="0 0.02 0"/>
        <site name="LH_back_insertion" pos="0 0.02 0"/>
        <site name="LH_up_origin" pos="0 0.02 0.03"/>
        <site name="LH_down_origin" pos="0 0.02 -0.03"/>
        <geom name="LH_strut_geom" type="capsule" fromto="0 0.02 -0.03 0 0.02 0.03"
              size="0.003" mass="0.002" contype="0" conaffinity="0" rgba="0.4 0.4 0.45 1"/>
        <body name="LH_femur" pos="0 0.02 0">
          <joint name="LH_lift" axis="1 0 0" range="-30 30"/>
          <geom name="LH_femur_geom" type="capsule" fromto="0 0 0 0 0.05 -0.07"
                size="0.007" mass="0.05" rgba="0.3 0.5 0.8 1"/>
          <geom name="LH_foot_geom" type="capsule" fromto="-0.035 0.05 -0.07 0.035 0.05 -0.07"
                size="0.01" mass="0.005" rgba="0.2 0.2 0.2 1"/>
          <site name="LH_up_insertion" pos="0 0.025 0"/>
          <site name="LH_down_insertion" pos="0 0.025 0"/>
          <site name="LH_foot_site" type="capsule" fromto="-0.035 0.05 -0.07 0.035 0.05 -0.07"
                size="0.0125" rgba="0 0 0 0"/>
        </body>
      </body>
      <body name="RH_coxa" pos="-0.09 -0.06 0">
        <joint name="RH_swing" axis="0 0 1" range="-30 30"/>
        <geom name="RH_coxa_geom" type="capsule" fromto="0 0 0 0 -0.02 0" size="0.008"
              mass="0.01" contype="0" conaffinity="0" rgba="0.4 0.4 0.45 1"/>
        <site name="RH_fwd_insertion" pos="0 -0.02 0"/>
        <site name="RH_back_insertion" pos="0 -0.02 0"/>
        <site name="RH_up_origin" pos="0 -0.02 0.03"/>
        <site name="RH_down_origin" pos="0 -0.02 -0.03"/>
        <geom name="RH_strut_geom" type="capsule" fromto="0 -0.02 -0.03 0 -0.02 0.03"
              size="0.003" mass="0.002" contype="0" conaffinity="0" rgba="0.4 0.4 0.45 1"/>
        <body name="RH_femur" pos="0 -0.02 0">
          <joint name="RH_lift" axis="-1 0 0" range="-30 30"/>
          <geom name="RH_femur_geom" type="capsule" fromto="0 0 0 0 -0.05 -0.07"
                size="0.007" mass="0.05" rgba="0.3 0.5 0.8 1"/>
          <geom name="RH_foot_geom" type="capsule" fromto="-0.035 -0.05 -0.07 0.035 -0.05 -0.07"
                size="0.01" mass="0.005" rgba="0.2 0.2 0.2 1"/>
          <site name="RH_up_insertion" pos="0 -0.025 0"/>
          <site name="RH_down_insertion" pos="0 -0.025 0"/>
          <site name="RH_foot_site" type="capsule" fromto="-0.035 -0.05 -0.07 0.035 -0.05 -0.07"
                size="0.0125" rgba="0 0 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="LF_up"><site site="LF_up_origin"/><site site="LF_up_insertion"/></spatial>
    <spatial name="LF_down"><site site="LF_down_origin"/><site site="LF_down_insertion"/></spatial>
    <spatial name="LF_fwd"><site site="LF_fwd_origin"/><site site="LF_fwd_insertion"/></spatial>
    <spatial name="LF_back"><site site="LF_back_origin"/><site site="LF_back_insertion"/></spatial>
    <spatial name="RF_up"><site site="RF_up_origin"/><site site="RF_up_insertion"/></spatial>
    <spatial name="RF_down"><site site="RF_down_origin"/><site site="RF_down_insertion"/></spatial>
    <spatial name="RF_fwd"><site site="RF_fwd_origin"/><site site="RF_fwd_insertion"/></spatial>
    <spatial name="RF_back"><site site="RF_back_origin"/><site site="RF_back_insertion"/></spatial>
    <spatial name="LH_up"><site site="LH_up_origin"/><site site="LH_up_insertion"/></spatial>
    <spatial name="LH_down"><site site="LH_down_origin"/><site site="LH_down_insertion"/></spatial>
    <spatial name="LH_fwd"><site site="LH_fwd_origin"/><site site="LH_fwd_insertion"/></spatial>
    <spatial name="LH_back"><site site="LH_back_origin"/><site site="LH_back_insertion"/></spatial>
    <spatial name="RH_up"><site site="RH_up_origin"/><site site="RH_up_insertion"/></spatial>
    <spatial name="RH_down"><site site="RH_down_origin"/><site site="RH_down_insertion"/></spatial>
    <spatial name="RH_fwd"><site site="RH_fwd_origin"/><site site="RH_fwd_insertion"/></spatial>
    <spatial name="RH_back"><site site="RH_back_origin"/><site site="RH_back_insertion"/></spatial>
  </tendon>
  <actuator>
    <!-- the hexapod's pull-only muscle actuators (musclerun sets gain and bias from K_s) -->
    <general name="LF_up" tendon="LF_up" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="LF_down" tendon="LF_down" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="LF_fwd" tendon="LF_fwd" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="LF_back" tendon="LF_back" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="RF_up" tendon="RF_up" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="RF_down" tendon="RF_down" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="RF_fwd" tendon="RF_fwd" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="RF_back" tendon="RF_back" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="LH_up" tendon="LH_up" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="LH_down" tendon="LH_down" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="LH_fwd" tendon="LH_fwd" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="LH_back" tendon="LH_back" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="RH_up" tendon="RH_up" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="RH_down" tendon="RH_down" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="RH_fwd" tendon="RH_fwd" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
    <general name="RH_back" tendon="RH_back" gainprm="3000" biasprm="0 -3000 -1" forcerange="-50 0"/>
  </actuator>
  <sensor>
    <framepos name="torso_pos" objtype="body" objname="torso"/>
    <framequat name="torso_quat" objtype="body" objname="torso"/>
    <touch name="LF_foot" site="LF_foot_site"/>
    <jointpos name="LF_lift_pos" joint="LF_lift"/>
    <jointpos name="LF_swing_pos" joint="LF_swing"/>
    <touch name="RF_foot" site="RF_foot_site"/>
    <jointpos name="RF_lift_pos" joint="RF_lift"/>
    <jointpos name="RF_swing_pos" joint="RF_swing"/>
    <touch name="LH_foot" site="LH_foot_site"/>
    <jointpos name="LH_lift_pos" joint="LH_lift"/>
    <jointpos name="LH_swing_pos" joint="LH_swing"/>
    <touch name="RH_foot" site="RH_foot_site"/>
    <jointpos name="RH_lift_pos" joint="RH_lift"/>
    <jointpos name="RH_swing_pos" joint="RH_swing"/>
  </sensor>
</mujoco>
