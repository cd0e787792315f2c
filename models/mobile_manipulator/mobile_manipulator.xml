<mujoco model="mobile_manipulator">
  <!--
    Mobile manipulator: the mobile base of ../mobile_base with a KUKA LWR 4+ of
    ../kuka_lwr4 bolted on top, 0.15 m ahead of the chassis centre, and a smaller tray on the
    rear half. The arm's bodies, joints, actuators and attachment_site are written out here with
    exactly the same names and numbers as in kuka_lwr4.xml (MJCF include cannot nest a body
    inside another); tests/test_models.py checks that the two copies stay identical.
  -->
  <compiler angle="radian" autolimits="true"/>

  <option integrator="implicitfast"/>

  <default>
    <default class="mobile_manipulator">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0"/>
        <default class="segment">
          <geom type="capsule" material="kuka_orange"/>
        </default>
        <default class="housing">
          <geom type="cylinder" material="kuka_grey"/>
        </default>
        <default class="wheel">
          <geom type="cylinder" size="0.05 0.02" quat="0.707107 0.707107 0 0"
            material="base_tyre"/>
        </default>
      </default>
      <default class="collision">
        <geom group="3" type="capsule" density="0"/>
        <default class="tray">
          <geom type="box" friction="0.8 0.01 0.01" margin="0.001"/>
        </default>
      </default>
      <default class="mobile_base">
        <joint damping="5" armature="1"/>
        <default class="planar">
          <position kp="4000" kv="1000" forcerange="-150 150" ctrlrange="-10 10"/>
        </default>
      </default>
      <default class="kuka_lwr4">
        <joint armature="0.1" damping="0.5" actuatorgravcomp="true"/>
        <position inheritrange="1"/>
        <default class="j_big">
          <joint range="-2.967060 2.967060" actuatorfrcrange="-176 176"/>
          <position kp="2000" kv="200" forcerange="-176 176"/>
        </default>
        <default class="j_mid">
          <joint armature="0.05" actuatorfrcrange="-100 100"/>
          <position kp="1000" kv="60" forcerange="-100 100"/>
        </default>
        <default class="j_small">
          <joint armature="0.02" damping="0.2" actuatorfrcrange="-30 30"/>
          <position kp="300" kv="12" forcerange="-30 30"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <material name="base_body" rgba="0.72 0.73 0.75 1"/>
    <material name="base_trim" rgba="0.15 0.35 0.6 1"/>
    <material name="base_tyre" rgba="0.08 0.08 0.08 1"/>
    <material name="base_tray" rgba="0.3 0.32 0.35 1"/>
    <material name="kuka_orange" rgba="1.0 0.45 0.05 1"/>
    <material name="kuka_grey" rgba="0.55 0.56 0.58 1"/>
    <material name="kuka_dark" rgba="0.15 0.15 0.16 1"/>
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
      <!-- arm mounting plate on the front half, top at z = 0.35 -->
      <geom class="visual" type="box" size="0.15 0.215 0.01" pos="0.15 0 0.34" material="base_trim"/>
      <geom name="mount_plate_collision" class="collision" type="box" size="0.15 0.215 0.01"
        pos="0.15 0 0.34"/>
      <!-- tray on the rear half: plate with low rims, top of the plate at z = 0.35 -->
      <geom name="tray_surface" class="tray" size="0.14 0.215 0.01" pos="-0.15 0 0.34"/>
      <geom name="tray_rim_front" class="tray" size="0.005 0.22 0.0075" pos="-0.005 0 0.3575"/>
      <geom name="tray_rim_back" class="tray" size="0.005 0.22 0.0075" pos="-0.295 0 0.3575"/>
      <geom name="tray_rim_left" class="tray" size="0.14 0.005 0.0075" pos="-0.15 0.22 0.3575"/>
      <geom name="tray_rim_right" class="tray" size="0.14 0.005 0.0075" pos="-0.15 -0.22 0.3575"/>
      <geom class="visual" type="box" size="0.14 0.215 0.01" pos="-0.15 0 0.34" material="base_tray"/>
      <geom class="visual" type="box" size="0.005 0.22 0.0075" pos="-0.005 0 0.3575"
        material="base_trim"/>
      <geom class="visual" type="box" size="0.005 0.22 0.0075" pos="-0.295 0 0.3575"
        material="base_trim"/>
      <geom class="visual" type="box" size="0.14 0.005 0.0075" pos="-0.15 0.22 0.3575"
        material="base_trim"/>
      <geom class="visual" type="box" size="0.14 0.005 0.0075" pos="-0.15 -0.22 0.3575"
        material="base_trim"/>
      <site name="tray" pos="-0.15 0 0.35" size="0.01" rgba="0 1 0 0"/>

      <body name="base" pos="0.15 0 0.35" childclass="kuka_lwr4">
        <inertial pos="0 0 0.055" mass="2.0" diaginertia="0.004467 0.004467 0.0049"/>
        <geom class="visual" type="cylinder" size="0.07 0.05" pos="0 0 0.05" material="kuka_grey"/>
        <geom class="visual" type="cylinder" size="0.085 0.005" pos="0 0 0.005" material="kuka_dark"/>
        <geom name="base_collision" class="collision" type="cylinder" size="0.07 0.055"
          pos="0 0 0.055"/>

        <body name="link1" pos="0 0 0.11" gravcomp="1">
          <inertial pos="0 0 0.12" mass="2.7" diaginertia="0.01764 0.01764 0.00486"/>
          <joint name="joint1" class="j_big" axis="0 0 1"/>
          <geom class="segment" size="0.06" fromto="0 0 0.03 0 0 0.14"/>
          <geom class="housing" size="0.065 0.065" pos="0 0 0.2" quat="0.707107 0.707107 0 0"/>
          <geom class="housing" size="0.062 0.012" pos="0 0 0.012" material="kuka_dark"/>
          <geom name="link1_collision" class="collision" size="0.065" fromto="0 0 0.03 0 0 0.2"/>

          <body name="link2" pos="0 0 0.2" gravcomp="1">
            <inertial pos="0 0 0.08" mass="2.7" diaginertia="0.01764 0.01764 0.00486"/>
            <joint name="joint2" class="j_big" axis="0 1 0" range="-2.094395 2.094395"/>
            <geom class="segment" size="0.06" fromto="0 0 0.06 0 0 0.17"/>
            <geom name="link2_collision" class="collision" size="0.06" fromto="0 0 0 0 0 0.17"/>

            <body name="link3" pos="0 0 0.2" gravcomp="1">
              <inertial pos="0 0 0.12" mass="2.4" diaginertia="0.01568 0.01568 0.00432"/>
              <joint name="joint3" class="j_mid" axis="0 0 1" range="-2.967060 2.967060"/>
              <geom class="segment" size="0.06" fromto="0 0 0.03 0 0 0.14"/>
              <geom class="housing" size="0.065 0.065" pos="0 0 0.2" quat="0.707107 0.707107 0 0"/>
              <geom class="housing" size="0.062 0.012" pos="0 0 0.012" material="kuka_dark"/>
              <geom name="link3_collision" class="collision" size="0.06" fromto="0 0 0.03 0 0 0.2"/>

              <body name="link4" pos="0 0 0.2" gravcomp="1">
                <inertial pos="0 0 0.08" mass="2.4" diaginertia="0.01466 0.01466 0.00432"/>
                <joint name="joint4" class="j_mid" axis="0 -1 0" range="-2.094395 2.094395"/>
                <geom class="segment" size="0.06" fromto="0 0 0.06 0 0 0.16"/>
                <geom name="link4_collision" class="collision" size="0.06" fromto="0 0 0 0 0 0.15"/>

                <body name="link5" pos="0 0 0.19" gravcomp="1">
                  <inertial pos="0 0 0.09" mass="1.8" diaginertia="0.007361 0.007361 0.002723"/>
                  <joint name="joint5" class="j_mid" axis="0 0 1" range="-2.967060 2.967060"/>
                  <geom class="segment" size="0.055" fromto="0 0 0.03 0 0 0.13"/>
                  <geom class="housing" size="0.057 0.012" pos="0 0 0.012" material="kuka_dark"/>
                  <geom class="housing" size="0.045 0.03" pos="0 0 0.16" material="kuka_orange"/>
                  <geom name="link5_collision" class="collision" size="0.055"
                    fromto="0 0 0.02 0 0 0.13"/>

                  <body name="link6" pos="0 0 0.2" gravcomp="1">
                    <inertial pos="0 0 0" mass="1.6" diaginertia="0.00336 0.00288 0.00336"/>
                    <joint name="joint6" class="j_small" axis="0 1 0" range="-2.094395 2.094395"/>
                    <geom class="housing" size="0.06 0.045" quat="0.707107 0.707107 0 0"
                      material="kuka_orange"/>
                    <geom class="housing" size="0.062 0.008" pos="0 0.045 0"
                      quat="0.707107 0.707107 0 0"/>
                    <geom class="housing" size="0.062 0.008" pos="0 -0.045 0"
                      quat="0.707107 0.707107 0 0"/>
                    <geom name="link6_collision" class="collision" size="0.06"
                      fromto="0 -0.04 0 0 0.04 0"/>

                    <body name="link7" pos="0 0 0.05" gravcomp="1">
                      <inertial pos="0 0 0.005" mass="0.4" diaginertia="0.0002433 0.0002433 0.00032"/>
                      <joint name="joint7" class="j_small" axis="0 0 1" range="-2.967060 2.967060"/>
                      <geom class="housing" size="0.04 0.024" pos="0 0 0.004" material="kuka_grey"/>
                      <geom class="housing" size="0.031 0.002" pos="0 0 0.026" material="kuka_dark"/>
                      <geom name="link7_collision" class="collision" type="cylinder"
                        size="0.04 0.024" pos="0 0 0.004"/>
                      <site name="attachment_site" pos="0 0 0.028" size="0.01" rgba="1 0 0 0"/>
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

  <contact>
    <exclude body1="mobile_base" body2="base"/>
    <exclude body1="base" body2="link1"/>
    <exclude body1="link1" body2="link2"/>
    <exclude body1="link2" body2="link3"/>
    <exclude body1="link3" body2="link4"/>
    <exclude body1="link4" body2="link5"/>
    <exclude body1="link5" body2="link6"/>
    <exclude body1="link6" body2="link7"/>
    <!-- the wrist housing keeps link 7 clear of link 5 within joint 6's limits -->
    <exclude body1="link5" body2="link7"/>
  </contact>

  <actuator>
    <position name="actuator_base_x" class="planar" joint="base_x"/>
    <position name="actuator_base_y" class="planar" joint="base_y"/>
    <position name="actuator_base_yaw" class="planar" joint="base_yaw" kp="600" kv="200"
      forcerange="-60 60" ctrlrange="-6.283185 6.283185"/>
    <position name="actuator1" class="j_big" joint="joint1"/>
    <position name="actuator2" class="j_big" joint="joint2"/>
    <position name="actuator3" class="j_mid" joint="joint3"/>
    <position name="actuator4" class="j_mid" joint="joint4"/>
    <position name="actuator5" class="j_mid" joint="joint5" kv="25"/>
    <position name="actuator6" class="j_small" joint="joint6"/>
    <position name="actuator7" class="j_small" joint="joint7"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0 0 0.5 0 -1.2 0 0.9 0" ctrl="0 0 0 0 0.5 0 -1.2 0 0.9 0"/>
  </keyframe>
</mujoco>
