<!-- The scene of tasks/jaco.toml: a floor and a low wall in front of the Kinova Jaco arm
     that dm_control ships. The arm itself is not here: the task file loads it in place
     from the installed dm_control ([task] model = "dm_control:third_party/kinova/jaco_arm.xml")
     and adds this file's world to it ([task] scene), every name prefixed with "scene/". -->
<mujoco model="jaco_wall">
  <asset>
    <material name="floor" rgba="0.85 0.85 0.8 1"/>
    <material name="wall" rgba="0.55 0.6 0.7 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 2.5" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="1.2 1.2 0.05" material="floor"/>
    <!-- x -0.26..-0.24 (in front of the arm, on the side it bends to at joint_1 = 0), 0.35 m high -->
    <geom name="wall" type="box" pos="-0.25 0.05 0.175" size="0.01 0.45 0.175" material="wall"/>
  </worldbody>
</mujoco>
