<mujoco model="mobile_base">
  <!--
    Holonomic mobile robot with a flat tray on top (a non-prehensile end-effector).
    Footprint 0.60 m x 0.45 m, tray surface 0.35 m above the floor.
    The chassis moves in the plane through three joints on one body: base_x and base_y
    (world-frame slides) then base_yaw (hinge about the chassis z axis), each driven by a
    position actuator. The wheels are visual only: the chassis collision box stays 5 cm above
    the floor, so the planar joints carry the robot without wheel-floor contact.
  -->
  <compiler angle="radian" autolimits="true"/>

  <option integrator="implicitfast"/>

  <default>
    <default class="mobile_base">
      <joint damping="5" armature="1"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0"/>
      </default>
      <default class="collision">
        <geom group="3" density="0"/>
        <default class="tray">
          <geom type="box" friction="0.8 0.01 0.01" margin="0.001"/>
        </default>
      </default>
      <default class="wheel">
        <geom type="cylinder" size="0.05 0.02" quat="0.707107 0.707107 0 0" group="2"
          contype="0" conaffinity="0" density="0" material="base_tyre"/>
      </default>
      <default class="planar">
        <position kp="4000" kv="900" forcerange="-150 150" ctrlrange="-10 10"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="base_body" rgba="0.72 0.73 0.75 1"/>
    <material name="base_trim" rgba="0.15 0.35 0.6 1"/>
    <material name="base_tyre" rgba="0.08 0.08 0.08 1"/>
    <material name="base_tray" rgba="0.3 0.32 0.35 1"/>
  </asset>

  <worldbody>
    <body name="mobile_base" childclass="mobile_base">
      <joint name="base_x" type="slide" axis="1 0 0"/>
      <joint name="base_y" type="slide" axis="0 1 0"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0.18" mass="40" diaginertia="0.975 1.5 1.875"/>
      <!-- chassis -->
      <geom class="visual" type="box" size="0.3 0.225 0.135" pos="0 0 0.195" material="base_body"/>
      <geom class="visual" type="box" size="0.302 0.227 0.02" pos="0 0 0.08" material="base_trim"/>
      <geom name="chassis_collision" class="collision" type="box" size="0.3 0.225 0.14"
        pos="0 0 0.19"/>
      <!-- wheels (visual only) -->
      <geom class="wheel" pos="0.22 0.2 0.05"/>
      <geom class="wheel" pos="0.22 -0.2 0.05"/>
      <geom class="wheel" pos="-0.22 0.2 0.05"/>
      <geom class="wheel" pos="-0.22 -0.2 0.05"/>
      <!-- tray: plate with low rims, top of the plate at z = 0.35 -->
      <geom name="tray_surface" class="tray" size="0.29 0.215 0.01" pos="0 0 0.34"/>
      <geom name="tray_rim_front" class="tray" size="0.005 0.22 0.0075" pos="0.295 0 0.3575"/>
      <geom name="tray_rim_back" class="tray" size="0.005 0.22 0.0075" pos="-0.295 0 0.3575"/>
      <geom name="tray_rim_left" class="tray" size="0.29 0.005 0.0075" pos="0 0.22 0.3575"/>
      <geom name="tray_rim_right" class="tray" size="0.29 0.005 0.0075" pos="0 -0.22 0.3575"/>
      <geom class="visual" type="box" size="0.29 0.215 0.01" pos="0 0 0.34" material="base_tray"/>
      <geom class="visual" type="box" size="0.005 0.22 0.0075" pos="0.295 0 0.3575"
        material="base_trim"/>
      <geom class="visual" type="box" size="0.005 0.22 0.0075" pos="-0.295 0 0.3575"
        material="base_trim"/>
      <geom class="visual" type="box" size="0.29 0.005 0.0075" pos="0 0.22 0.3575"
        material="base_trim"/>
      <geom class="visual" type="box" size="0.29 0.005 0.0075" pos="0 -0.22 0.3575"
        material="base_trim"/>
      <site name="tray" pos="0 0 0.35" size="0.01" rgba="0 1 0 0"/>
    </body>
  </worldbody>

  <actuator>
    <position name="actuator_base_x" class="planar" joint="base_x"/>
    <position name="actuator_base_y" class="planar" joint="base_y"/>
    <position name="actuator_base_yaw" class="planar" joint="base_yaw" kp="600" kv="120"
      forcerange="-60 60" ctrlrange="-6.283185 6.283185"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0" ctrl="0 0 0"/>
  </keyframe>
</mujoco>
