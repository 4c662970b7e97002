<!-- A low wall of ours on the Fetch's table (gymnasium-robotics' reach.xml: table0, top at 0.4 m). -->
<mujoco model="fetch_wall">
  <worldbody>
    <geom name="wall" type="box" pos="1.25 0.5 0.43" size="0.01 0.3 0.03" rgba="0.55 0.6 0.7 1"/>
  </worldbody>
</mujoco>
