<!-- The scene of tasks/manipulator.toml: a table above the shoulder of dm_control's planar
     manipulator (suite/manipulator.xml, which moves in the x-z plane) and a post on the
     floor before it. The arm and its own props are not here: the task file loads the model
     in place and adds this file's world to it, names prefixed with "scene/". -->
<mujoco model="manipulator_table">
  <asset><material name="table" rgba="0.55 0.6 0.7 1"/></asset>
  <worldbody>
    <geom name="table" type="box" pos="0.42 0 0.5" size="0.2 0.05 0.015" material="table"/>
    <geom name="post" type="box" pos="0.18 0 0.1" size="0.015 0.05 0.1" material="table"/>
  </worldbody>
</mujoco>
