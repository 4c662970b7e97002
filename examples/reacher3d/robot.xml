<!-- A small 3-D arm as robots come in the wild: torque motors (no position servos),
     gravity on, its own names, obstacles marked by name (pillar_*) and by geom group
     (group 3, the shelf). rrcc adds a position servo to each joint when it loads it. -->
<mujoco model="reacher3d">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <default>
    <joint type="hinge" damping="0.5" armature="0.01"/>
    <geom rgba="0.8 0.5 0.2 1"/>
    <motor ctrlrange="-1 1"/>
    <default class="scenery">
      <geom rgba="0.5 0.5 0.55 1"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 2" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="1 1 0.05" class="scenery"/>
    <geom name="pillar_a" class="scenery" type="box" pos="0.35 -0.25 0.25" size="0.04 0.04 0.25"/>
    <geom name="pillar_b" class="scenery" type="box" pos="-0.3 0.3 0.25" size="0.04 0.04 0.25"/>
    <geom name="shelf" class="scenery" type="box" pos="-0.4 -0.2 0.3" size="0.1 0.15 0.02" group="3"/>
    <body name="pedestal">
      <geom name="pedestal" type="cylinder" pos="0 0 0.025" size="0.05 0.025" rgba="0.3 0.3 0.3 1"/>
      <body name="turret" pos="0 0 0.1">
        <joint name="shoulder_yaw" axis="0 0 1" range="-170 170"/>
        <geom name="turret" type="sphere" size="0.04"/>
        <body name="upper_arm" pos="0 0 0.04">
          <joint name="shoulder_pitch" axis="0 1 0" range="-90 90"/>
          <geom name="upper_arm" type="capsule" fromto="0 0 0 0 0 0.3" size="0.025"/>
          <body name="forearm" pos="0 0 0.3">
            <joint name="elbow" axis="0 1 0" range="-150 150"/>
            <geom name="forearm" type="capsule" fromto="0 0 0 0 0 0.25" size="0.02"/>
            <body name="hand" pos="0 0 0.25">
              <joint name="wrist" axis="0 1 0" range="-120 120"/>
              <geom name="palm" type="capsule" fromto="0 0 0 0 0 0.06" size="0.015"/>
              <geom name="fingertip" type="sphere" pos="0 0 0.08" size="0.015" rgba="0.9 0.2 0.2 1"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="yaw_motor" joint="shoulder_yaw" gear="20"/>
    <motor name="pitch_motor" joint="shoulder_pitch" gear="20"/>
    <motor name="elbow_motor" joint="elbow" gear="10"/>
    <motor name="wrist_motor" joint="wrist" gear="5"/>
  </actuator>
</mujoco>
