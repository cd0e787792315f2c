<mujoco model="conveyor">
  <!--
    Belt conveyor, 2.0 m long (x) and 0.4 m wide (y), belt top 0.75 m above the floor,
    carrying a pallet on the slide joint "pallet_slide" along the belt (x). The position
    actuator "pallet_drive" sets the pallet position in metres from the belt centre
    (travel -0.8 to 0.8; its control range reaches 0.3 m beyond, for the velocity lead
    kv / kp times the velocity that the physics world adds to its targets). The site "pallet" marks the centre of the pallet's top surface:
    the movable end-effector of Fig. 2c. The belt itself does not move; the pallet rides
    1 mm above it on its joint.
  -->
  <compiler angle="radian" autolimits="true"/>

  <option integrator="implicitfast"/>

  <default>
    <default class="conveyor">
      <joint damping="5" armature="0.5"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" type="box"/>
      </default>
      <default class="collision">
        <geom group="3" density="0" type="box"/>
        <default class="pallet">
          <geom friction="0.8 0.01 0.01" margin="0.001"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <material name="conveyor_belt" rgba="0.12 0.12 0.12 1"/>
    <material name="conveyor_frame" rgba="0.55 0.6 0.65 1"/>
    <material name="conveyor_roller" rgba="0.7 0.7 0.72 1"/>
    <material name="pallet_wood" rgba="0.8 0.62 0.35 1"/>
    <material name="pallet_rim" rgba="0.2 0.45 0.25 1"/>
  </asset>

  <worldbody>
    <body name="conveyor" childclass="conveyor">
      <!-- belt: top at 0.75 -->
      <geom class="visual" size="1.0 0.2 0.02" pos="0 0 0.73" material="conveyor_belt"/>
      <geom name="belt" class="collision" size="1.0 0.2 0.02" pos="0 0 0.73"/>
      <!-- end rollers -->
      <geom class="visual" type="cylinder" size="0.02 0.2" pos="1.0 0 0.73"
        quat="0.707107 0.707107 0 0" material="conveyor_roller"/>
      <geom class="visual" type="cylinder" size="0.02 0.2" pos="-1.0 0 0.73"
        quat="0.707107 0.707107 0 0" material="conveyor_roller"/>
      <!-- side frames under the belt edges -->
      <geom class="visual" size="1.02 0.01 0.04" pos="0 0.21 0.71" material="conveyor_frame"/>
      <geom class="visual" size="1.02 0.01 0.04" pos="0 -0.21 0.71" material="conveyor_frame"/>
      <geom name="conveyor_frame_left" class="collision" size="1.02 0.01 0.04" pos="0 0.21 0.71"/>
      <geom name="conveyor_frame_right" class="collision" size="1.02 0.01 0.04"
        pos="0 -0.21 0.71"/>
      <!-- legs -->
      <geom class="visual" size="0.025 0.025 0.335" pos="0.9 0.19 0.335" material="conveyor_frame"/>
      <geom class="visual" size="0.025 0.025 0.335" pos="0.9 -0.19 0.335"
        material="conveyor_frame"/>
      <geom class="visual" size="0.025 0.025 0.335" pos="-0.9 0.19 0.335"
        material="conveyor_frame"/>
      <geom class="visual" size="0.025 0.025 0.335" pos="-0.9 -0.19 0.335"
        material="conveyor_frame"/>
      <geom name="conveyor_leg0" class="collision" size="0.025 0.025 0.335" pos="0.9 0.19 0.335"/>
      <geom name="conveyor_leg1" class="collision" size="0.025 0.025 0.335"
        pos="0.9 -0.19 0.335"/>
      <geom name="conveyor_leg2" class="collision" size="0.025 0.025 0.335"
        pos="-0.9 0.19 0.335"/>
      <geom name="conveyor_leg3" class="collision" size="0.025 0.025 0.335"
        pos="-0.9 -0.19 0.335"/>

      <!-- pallet: 0.3 x 0.3 m plate, 3 cm thick, with 1 cm rims; plate top 0.031 m above belt -->
      <body name="pallet" pos="0 0 0.75">
        <joint name="pallet_slide" type="slide" axis="1 0 0" range="-0.8 0.8"/>
        <inertial pos="0 0 0.016" mass="2.0" diaginertia="0.0152 0.0152 0.03"/>
        <geom class="visual" size="0.15 0.15 0.015" pos="0 0 0.016" material="pallet_wood"/>
        <geom class="visual" size="0.005 0.15 0.005" pos="0.145 0 0.036" material="pallet_rim"/>
        <geom class="visual" size="0.005 0.15 0.005" pos="-0.145 0 0.036" material="pallet_rim"/>
        <geom class="visual" size="0.14 0.005 0.005" pos="0 0.145 0.036" material="pallet_rim"/>
        <geom class="visual" size="0.14 0.005 0.005" pos="0 -0.145 0.036" material="pallet_rim"/>
        <geom name="pallet_plate" class="pallet" size="0.15 0.15 0.015" pos="0 0 0.016"/>
        <geom name="pallet_rim0" class="pallet" size="0.005 0.15 0.005" pos="0.145 0 0.036"/>
        <geom name="pallet_rim1" class="pallet" size="0.005 0.15 0.005" pos="-0.145 0 0.036"/>
        <geom name="pallet_rim2" class="pallet" size="0.14 0.005 0.005" pos="0 0.145 0.036"/>
        <geom name="pallet_rim3" class="pallet" size="0.14 0.005 0.005" pos="0 -0.145 0.036"/>
        <site name="pallet" pos="0 0 0.031" size="0.01" rgba="0 1 0 0"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="conveyor" body2="pallet"/>
  </contact>

  <actuator>
    <position name="pallet_drive" joint="pallet_slide" ctrlrange="-1.1 1.1" kp="200" kv="60"
      forcerange="-20 20"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0" ctrl="0"/>
  </keyframe>
</mujoco>
