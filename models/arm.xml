<!-- A planar two-joint arm (shoulder, elbow) driven by two antagonistic pairs of pull-only
     muscles on spatial tendons; no legs, no free body. The hinge axes are vertical, so
     gravity exerts no torque: the motion comes from the muscles alone. The file has no
     actuators: the experiment's body section names the muscle tendons and musclerun adds
     its pull-only actuator to each. -->
<mujoco model="arm">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>
  <default>
    <joint armature="5e-4" damping="0.002"/>
    <site size="0.004" rgba="0.9 0.2 0.2 1"/>
    <tendon width="0.002" rgba="0.8 0.3 0.3 1"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.25 0.3 0.35" rgb2="0.35 0.4 0.45"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 1" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <camera name="overview" pos="0.1 -0.35 0.35" xyaxes="1 0 0 0 0.7 0.7"/>
    <geom name="floor" type="plane" size="0.6 0.6 0.01" pos="0 0 -0.05" material="grid"/>
    <body name="base">
      <geom name="base_geom" type="box" size="0.03 0.05 0.01" pos="-0.03 0 0" rgba="0.5 0.5 0.5 1"/>
      <site name="shoulder_flexor_origin" pos="-0.03 0.04 0"/>
      <site name="shoulder_extensor_origin" pos="-0.03 -0.04 0"/>
      <body name="upper_arm">
        <joint name="shoulder" type="hinge" axis="0 0 1" range="-45 45"/>
        <geom name="upper_arm_geom" type="capsule" fromto="0 0 0 0.1 0 0" size="0.008"
              mass="0.05" rgba="0.3 0.5 0.8 1"/>
        <site name="shoulder_flexor_insertion" pos="0.03 0.01 0"/>
        <site name="shoulder_extensor_insertion" pos="0.03 -0.01 0"/>
        <geom name="elbow_strut_geom" type="capsule" fromto="0.07 -0.04 0 0.07 0.04 0" size="0.004"
              mass="0.005" rgba="0.5 0.5 0.5 1"/>
        <site name="elbow_flexor_origin" pos="0.07 0.04 0"/>
        <site name="elbow_extensor_origin" pos="0.07 -0.04 0"/>
        <body name="forearm" pos="0.1 0 0">
          <joint name="elbow" type="hinge" axis="0 0 1" range="-45 45"/>
          <geom name="forearm_geom" type="capsule" fromto="0 0 0 0.08 0 0" size="0.007"
                mass="0.03" rgba="0.3 0.7 0.6 1"/>
          <site name="elbow_flexor_insertion" pos="0.03 0.01 0"/>
          <site name="elbow_extensor_insertion" pos="0.03 -0.01 0"/>
          <site name="hand" pos="0.08 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="shoulder_flexor">
      <site site="shoulder_flexor_origin"/>
      <site site="shoulder_flexor_insertion"/>
    </spatial>
    <spatial name="shoulder_extensor">
      <site site="shoulder_extensor_origin"/>
      <site site="shoulder_extensor_insertion"/>
    </spatial>
    <spatial name="elbow_flexor">
      <site site="elbow_flexor_origin"/>
      <site site="elbow_flexor_insertion"/>
    </spatial>
    <spatial name="elbow_extensor">
      <site site="elbow_extensor_origin"/>
      <site site="elbow_extensor_insertion"/>
    </spatial>
  </tendon>
</mujoco>
