<!-- A block of ours on the pusher's table (gymnasium's pusher_v5.xml: a plane at z = -0.325). -->
<mujoco model="pusher_block">
  <worldbody>
    <geom name="block" type="box" pos="0.45 -0.3 -0.2" size="0.04 0.25 0.125" rgba="0.55 0.6 0.7 1"/>
  </worldbody>
</mujoco>
