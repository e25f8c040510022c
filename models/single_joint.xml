<!-- One hinge driven by an antagonistic pair of pull-only muscles (spatial tendons).
     The hinge axis is vertical, so gravity exerts no torque on the joint: the motion comes
     from the muscles alone. Actuator parameters (gain, bias, forcerange) are set by musclerun
     from the experiment file; the values here are placeholders that keep the file usable
     on its own (K_s = 100 N, span about 0.034 m, gamma = 1 N s/m, F_max = 50 N). -->
<mujoco model="single_joint">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>
  <default>
    <joint armature="5e-4" damping="0.002"/>
    <site size="0.004" rgba="0.9 0.2 0.2 1"/>
    <tendon width="0.002" rgba="0.8 0.3 0.3 1"/>
    <general biastype="affine" ctrllimited="false" forcelimited="true"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.25 0.3 0.35" rgb2="0.35 0.4 0.45"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 1" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <camera name="overview" pos="0.03 -0.25 0.25" xyaxes="1 0 0 0 0.7 0.7"/>
    <geom name="floor" type="plane" size="0.5 0.5 0.01" pos="0 0 -0.05" material="grid"/>
    <body name="base">
      <geom name="base_geom" type="box" size="0.03 0.05 0.01" pos="-0.03 0 0" rgba="0.5 0.5 0.5 1"/>
      <site name="flexor_origin" pos="-0.03 0.04 0"/>
      <site name="extensor_origin" pos="-0.03 -0.04 0"/>
      <body name="arm">
        <joint name="hinge" type="hinge" axis="0 0 1" range="-45 45"/>
        <geom name="arm_geom" type="capsule" fromto="0 0 0 0.1 0 0" size="0.008" mass="0.05"
              rgba="0.3 0.5 0.8 1"/>
        <site name="flexor_insertion" pos="0.03 0.01 0"/>
        <site name="extensor_insertion" pos="0.03 -0.01 0"/>
        <site name="tip" pos="0.1 0 0"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="flexor">
      <site site="flexor_origin"/>
      <site site="flexor_insertion"/>
    </spatial>
    <spatial name="extensor">
      <site site="extensor_origin"/>
      <site site="extensor_insertion"/>
    </spatial>
  </tendon>
  <actuator>
    <general name="flexor" tendon="flexor" gainprm="2900" biasprm="0 -2900 -1" forcerange="-50 0"/>
    <general name="extensor" tendon="extensor" gainprm="2900" biasprm="0 -2900 -1"
             forcerange="-50 0"/>
  </actuator>
  <sensor>
    <jointpos name="hinge_pos" joint="hinge"/>
    <tendonpos name="flexor_length" tendon="flexor"/>
    <tendonpos name="extensor_length" tendon="extensor"/>
  </sensor>
</mujoco>
