<mujoco model="rod_maze">
  <!-- Written by rrcc.env.mjcf; edit the builder, not this file. -->
  <compiler angle="degree" autolimits="true"/>
  <!-- A horizontal plane: gravity does no work on these joints. -->
  <option timestep="0.002" gravity="0 0 0" integrator="implicitfast"/>
  <default>
    <default class="robot">
      <geom type="capsule" size="0.01" rgba="0.85 0.45 0.15 1"/>
    </default>
    <default class="point">
      <site size="0.012" rgba="0.1 0.1 0.9 1"/>
    </default>
    <default class="obstacle">
      <geom rgba="0.45 0.45 0.5 1"/>
    </default>
    <default class="rod_joint">
      <joint damping="0.05" armature="0.01"/>
    </default>
  </default>
  <asset>
    <mesh name="obstacle_1" vertex="0.166666666667 -0.2 -0.05 0.166666666667 -0.2 0.05 -0.333333333333 0.1 -0.05 -0.333333333333 0.1 0.05 0.166666666667 0.1 -0.05 0.166666666667 0.1 0.05"/>
    <mesh name="obstacle_2" vertex="-0.166666666667 -0.083333333333 -0.05 -0.166666666667 -0.083333333333 0.05 -0.066666666667 0.166666666667 -0.05 -0.066666666667 0.166666666667 0.05 0.233333333333 -0.083333333333 -0.05 0.233333333333 -0.083333333333 0.05"/>
    <mesh name="obstacle_3" vertex="-0.092592592593 0.190740740741 -0.05 -0.092592592593 0.190740740741 0.05 0.157407407407 0.040740740741 -0.05 0.157407407407 0.040740740741 0.05 0.157407407407 -0.009259259259 -0.05 0.157407407407 -0.009259259259 0.05 -0.092592592593 -0.209259259259 -0.05 -0.092592592593 -0.209259259259 0.05"/>
    <mesh name="obstacle_4" vertex="-0.181666666667 0.205 -0.05 -0.181666666667 0.205 0.05 0.118333333333 0.005 -0.05 0.118333333333 0.005 0.05 0.168333333333 -0.245 -0.05 0.168333333333 -0.245 0.05 -0.181666666667 0.105 -0.05 -0.181666666667 0.105 0.05"/>
  </asset>
  <worldbody>
    <light name="light" pos="0.5 0.5 2" dir="0 0 -1"/>
    <geom name="floor" type="plane" pos="0.5 0.5 -0.05" size="0.6 0.6 0.01" contype="0" conaffinity="0" group="1" rgba="0.95 0.95 0.92 1"/>
    <geom name="wall_left" class="obstacle" type="box" pos="-0.025 0.5 0" size="0.025 0.55 0.05"/>
    <geom name="wall_right" class="obstacle" type="box" pos="1.025 0.5 0" size="0.025 0.55 0.05"/>
    <geom name="wall_bottom" class="obstacle" type="box" pos="0.5 -0.025 0" size="0.55 0.025 0.05"/>
    <geom name="wall_top" class="obstacle" type="box" pos="0.5 1.025 0" size="0.55 0.025 0.05"/>
    <geom name="obstacle_1" class="obstacle" type="mesh" mesh="obstacle_1" pos="0.833333333333 0.3 0"/>
    <geom name="obstacle_2" class="obstacle" type="mesh" mesh="obstacle_2" pos="0.566666666667 0.083333333333 0"/>
    <geom name="obstacle_3" class="obstacle" type="mesh" mesh="obstacle_3" pos="0.092592592593 0.309259259259 0"/>
    <geom name="obstacle_4" class="obstacle" type="mesh" mesh="obstacle_4" pos="0.181666666667 0.795 0"/>
    <geom name="goal" type="box" pos="0.85 0.65 0" size="0.05 0.05 0.05" contype="0" conaffinity="0" group="2" rgba="0.2 0.8 0.3 0.35"/>
    <body name="rod">
      <joint name="joint_x" class="rod_joint" type="slide" axis="1 0 0" range="0 1"/>
      <joint name="joint_y" class="rod_joint" type="slide" axis="0 1 0" range="0 1"/>
      <joint name="joint_theta" class="rod_joint" type="hinge" axis="0 0 1" range="0 180"/>
      <geom name="rod" class="robot" fromto="-0.2 0 0 0.2 0 0"/>
      <site name="centre" class="point"/>
    </body>
  </worldbody>
  <actuator>
    <position name="servo_x" joint="joint_x" kp="20" kv="2" inheritrange="1"/>
    <position name="servo_y" joint="joint_y" kp="20" kv="2" inheritrange="1"/>
    <position name="servo_theta" joint="joint_theta" kp="2" kv="0.2" inheritrange="1"/>
  </actuator>
</mujoco>
