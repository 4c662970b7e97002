<mujoco model="arm16">
  <!-- Written by rrcc.env.mjcf; edit the builder, not this file. -->
  <compiler angle="degree" autolimits="true"/>
  <!-- A horizontal plane: gravity does no work on these joints. -->
  <option timestep="0.002" gravity="0 0 0" integrator="implicitfast"/>
  <default>
    <default class="robot">
      <geom type="capsule" size="0.009375" rgba="0.85 0.45 0.15 1"/>
    </default>
    <default class="point">
      <site size="0.012" rgba="0.1 0.1 0.9 1"/>
    </default>
    <default class="obstacle">
      <geom rgba="0.45 0.45 0.5 1"/>
    </default>
    <default class="arm_joint">
      <joint type="hinge" axis="0 0 1" range="-135 135" damping="0.02" armature="0.05"/>
    </default>
    <default class="arm_servo">
      <position kp="150" kv="6" inheritrange="1"/>
    </default>
  </default>
  <asset>
    <mesh name="obstacle_1" vertex="-0.106666666667 -0.126666666667 -0.05 -0.106666666667 -0.126666666667 0.05 -0.106666666667 0.073333333333 -0.05 -0.106666666667 0.073333333333 0.05 0.093333333333 0.173333333333 -0.05 0.093333333333 0.173333333333 0.05 0.093333333333 -0.126666666667 -0.05 0.093333333333 -0.126666666667 0.05"/>
    <mesh name="obstacle_2" vertex="-0.275 -0.05 -0.05 -0.275 -0.05 0.05 0.275 -0.05 -0.05 0.275 -0.05 0.05 0.275 0.05 -0.05 0.275 0.05 0.05 -0.275 0.05 -0.05 -0.275 0.05 0.05"/>
  </asset>
  <worldbody>
    <light name="light" pos="0.5 0.5 2" dir="0 0 -1"/>
    <geom name="floor" type="plane" pos="0.5 0.5 -0.05" size="0.6 0.6 0.01" contype="0" conaffinity="0" group="1" rgba="0.95 0.95 0.92 1"/>
    <geom name="wall_left" class="obstacle" type="box" pos="-0.025 0.5 0" size="0.025 0.55 0.05"/>
    <geom name="wall_right" class="obstacle" type="box" pos="1.025 0.5 0" size="0.025 0.55 0.05"/>
    <geom name="wall_bottom" class="obstacle" type="box" pos="0.5 -0.025 0" size="0.55 0.025 0.05"/>
    <geom name="wall_top" class="obstacle" type="box" pos="0.5 1.025 0" size="0.55 0.025 0.05"/>
    <geom name="obstacle_1" class="obstacle" type="mesh" mesh="obstacle_1" pos="0.906666666667 0.126666666667 0"/>
    <geom name="obstacle_2" class="obstacle" type="mesh" mesh="obstacle_2" pos="0.275 0.5 0"/>
    <geom name="goal" type="box" pos="0.4 0.85 0" size="0.1 0.05 0.05" contype="0" conaffinity="0" group="2" rgba="0.2 0.8 0.3 0.35"/>
    <body name="base" pos="0.75 0.5 0">
      <geom name="base" type="cylinder" size="0.02 0.01" contype="0" conaffinity="0" group="1" rgba="0.2 0.2 0.2 1"/>
      <body name="link_1" pos="0 0 0">
        <joint name="joint_1" class="arm_joint"/>
        <geom name="link_1" class="robot" fromto="0 0 0 0.0375 0 0"/>
        <body name="link_2" pos="0.0375 0 0">
          <joint name="joint_2" class="arm_joint"/>
          <geom name="link_2" class="robot" fromto="0 0 0 0.0375 0 0"/>
          <body name="link_3" pos="0.0375 0 0">
            <joint name="joint_3" class="arm_joint"/>
            <geom name="link_3" class="robot" fromto="0 0 0 0.0375 0 0"/>
            <body name="link_4" pos="0.0375 0 0">
              <joint name="joint_4" class="arm_joint"/>
              <geom name="link_4" class="robot" fromto="0 0 0 0.0375 0 0"/>
              <body name="link_5" pos="0.0375 0 0">
                <joint name="joint_5" class="arm_joint"/>
                <geom name="link_5" class="robot" fromto="0 0 0 0.0375 0 0"/>
                <body name="link_6" pos="0.0375 0 0">
                  <joint name="joint_6" class="arm_joint"/>
                  <geom name="link_6" class="robot" fromto="0 0 0 0.0375 0 0"/>
                  <body name="link_7" pos="0.0375 0 0">
                    <joint name="joint_7" class="arm_joint"/>
                    <geom name="link_7" class="robot" fromto="0 0 0 0.0375 0 0"/>
                    <body name="link_8" pos="0.0375 0 0">
                      <joint name="joint_8" class="arm_joint"/>
                      <geom name="link_8" class="robot" fromto="0 0 0 0.0375 0 0"/>
                      <body name="link_9" pos="0.0375 0 0">
                        <joint name="joint_9" class="arm_joint"/>
                        <geom name="link_9" class="robot" fromto="0 0 0 0.0375 0 0"/>
                        <body name="link_10" pos="0.0375 0 0">
                          <joint name="joint_10" class="arm_joint"/>
                          <geom name="link_10" class="robot" fromto="0 0 0 0.0375 0 0"/>
                          <body name="link_11" pos="0.0375 0 0">
                            <joint name="joint_11" class="arm_joint"/>
                            <geom name="link_11" class="robot" fromto="0 0 0 0.0375 0 0"/>
                            <body name="link_12" pos="0.0375 0 0">
                              <joint name="joint_12" class="arm_joint"/>
                              <geom name="link_12" class="robot" fromto="0 0 0 0.0375 0 0"/>
                              <body name="link_13" pos="0.0375 0 0">
                                <joint name="joint_13" class="arm_joint"/>
                                <geom name="link_13" class="robot" fromto="0 0 0 0.0375 0 0"/>
                                <body name="link_14" pos="0.0375 0 0">
                                  <joint name="joint_14" class="arm_joint"/>
                                  <geom name="link_14" class="robot" fromto="0 0 0 0.0375 0 0"/>
                                  <body name="link_15" pos="0.0375 0 0">
                                    <joint name="joint_15" class="arm_joint"/>
                                    <geom name="link_15" class="robot" fromto="0 0 0 0.0375 0 0"/>
                                    <body name="link_16" pos="0.0375 0 0">
                                      <joint name="joint_16" class="arm_joint"/>
                                      <geom name="link_16" class="robot" fromto="0 0 0 0.0375 0 0"/>
                                      <site name="tip" class="point" pos="0.0375 0 0"/>
                                    </body>
                                  </body>
                                </body>
                              </body>
                            </body>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="servo_1" class="arm_servo" joint="joint_1"/>
    <position name="servo_2" class="arm_servo" joint="joint_2"/>
    <position name="servo_3" class="arm_servo" joint="joint_3"/>
    <position name="servo_4" class="arm_servo" joint="joint_4"/>
    <position name="servo_5" class="arm_servo" joint="joint_5"/>
    <position name="servo_6" class="arm_servo" joint="joint_6"/>
    <position name="servo_7" class="arm_servo" joint="joint_7"/>
    <position name="servo_8" class="arm_servo" joint="joint_8"/>
    <position name="servo_9" class="arm_servo" joint="joint_9"/>
    <position name="servo_10" class="arm_servo" joint="joint_10"/>
    <position name="servo_11" class="arm_servo" joint="joint_11"/>
    <position name="servo_12" class="arm_servo" joint="joint_12"/>
    <position name="servo_13" class="arm_servo" joint="joint_13"/>
    <position name="servo_14" class="arm_servo" joint="joint_14"/>
    <position name="servo_15" class="arm_servo" joint="joint_15"/>
    <position name="servo_16" class="arm_servo" joint="joint_16"/>
  </actuator>
</mujoco>
