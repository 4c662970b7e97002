<!-- The scene of tasks/jaco_table.toml: a floor and a table with side panels in front of the
     Kinova Jaco arm that dm_control ships, a low wall before the table's open front. The arm
     is not here: the task file loads it in place from the installed dm_control and adds this
     file's world to it ([task] scene), every name prefixed with "scene/". The only way under
     the table is the slot between the wall top (0.12 m) and the table's underside (0.55 m). -->
<mujoco model="jaco_table">
  <asset>
    <material name="floor" rgba="0.85 0.85 0.8 1"/>
    <material name="table" rgba="0.55 0.6 0.7 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 2.5" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="1.2 1.2 0.05" material="floor"/>
    <!-- x -0.9..-0.3 (on the side the arm bends to at joint_1 = 0), top 0.55..0.58 m -->
    <geom name="table" type="box" pos="-0.6 0 0.565" size="0.3 0.5 0.015" material="table"/>
    <geom name="side_left" type="box" pos="-0.6 -0.5 0.275" size="0.3 0.01 0.275" material="table"/>
    <geom name="side_right" type="box" pos="-0.6 0.5 0.275" size="0.3 0.01 0.275" material="table"/>
    <geom name="wall" type="box" pos="-0.25 0 0.06" size="0.01 0.5 0.06" material="table"/>
  </worldbody>
</mujoco>
