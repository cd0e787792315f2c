<mujoco model="table">
  <!--
    Workbench: 1.2 m (x) by 0.8 m (y) top, top surface 0.75 m above the floor.
    Static (no joints). The site "surface" marks the centre of the top surface, z up.
  -->
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="table">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0"/>
      </default>
      <default class="collision">
        <geom group="3" density="0" type="box" margin="0.001"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="table_top" rgba="0.62 0.47 0.32 1"/>
    <material name="table_frame" rgba="0.25 0.26 0.28 1"/>
  </asset>

  <worldbody>
    <body name="table" childclass="table">
      <geom class="visual" type="box" size="0.6 0.4 0.02" pos="0 0 0.73" material="table_top"/>
      <geom name="table_top" class="collision" size="0.6 0.4 0.02" pos="0 0 0.73"/>
      <!-- apron under the top -->
      <geom class="visual" type="box" size="0.55 0.35 0.04" pos="0 0 0.67" material="table_frame"/>
      <!-- legs -->
      <geom class="visual" type="box" size="0.025 0.025 0.325" pos="0.55 0.35 0.325"
        material="table_frame"/>
      <geom class="visual" type="box" size="0.025 0.025 0.325" pos="0.55 -0.35 0.325"
        material="table_frame"/>
      <geom class="visual" type="box" size="0.025 0.025 0.325" pos="-0.55 0.35 0.325"
        material="table_frame"/>
      <geom class="visual" type="box" size="0.025 0.025 0.325" pos="-0.55 -0.35 0.325"
        material="table_frame"/>
      <geom name="table_leg0" class="collision" size="0.025 0.025 0.325" pos="0.55 0.35 0.325"/>
      <geom name="table_leg1" class="collision" size="0.025 0.025 0.325" pos="0.55 -0.35 0.325"/>
      <geom name="table_leg2" class="collision" size="0.025 0.025 0.325" pos="-0.55 0.35 0.325"/>
      <geom name="table_leg3" class="collision" size="0.025 0.025 0.325" pos="-0.55 -0.35 0.325"/>
      <site name="surface" pos="0 0 0.75" size="0.01" rgba="0 1 0 0"/>
    </body>
  </worldbody>
</mujoco>
