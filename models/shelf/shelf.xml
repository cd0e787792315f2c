<mujoco model="shelf">
  <!--
    Open shelf: 0.9 m wide (y), 0.4 m deep (x), 1.5 m tall, open towards +x.
    Three boards whose top surfaces are at z = 0.35, 0.75 and 1.15 m; the sites board0 (lowest)
    to board2 (highest) mark the centre of each board's top surface, z up.
    Static (no joints).
  -->
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="shelf">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" type="box" material="shelf_wood"/>
      </default>
      <default class="collision">
        <geom group="3" density="0" type="box" margin="0.001"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="shelf_wood" rgba="0.78 0.66 0.5 1"/>
    <material name="shelf_board" rgba="0.85 0.75 0.6 1"/>
  </asset>

  <worldbody>
    <body name="shelf" childclass="shelf">
      <!-- side panels, back panel, top cover -->
      <geom class="visual" size="0.2 0.01 0.75" pos="0 0.46 0.75"/>
      <geom class="visual" size="0.2 0.01 0.75" pos="0 -0.46 0.75"/>
      <geom class="visual" size="0.005 0.45 0.75" pos="-0.195 0 0.75"/>
      <geom class="visual" size="0.2 0.47 0.01" pos="0 0 1.49"/>
      <geom name="shelf_side_left" class="collision" size="0.2 0.01 0.75" pos="0 0.46 0.75"/>
      <geom name="shelf_side_right" class="collision" size="0.2 0.01 0.75" pos="0 -0.46 0.75"/>
      <geom name="shelf_back" class="collision" size="0.005 0.45 0.75" pos="-0.195 0 0.75"/>
      <geom name="shelf_top" class="collision" size="0.2 0.47 0.01" pos="0 0 1.49"/>
      <!-- boards: 2 cm thick, tops at 0.35, 0.75, 1.15 -->
      <geom class="visual" size="0.19 0.45 0.01" pos="0.005 0 0.34" material="shelf_board"/>
      <geom class="visual" size="0.19 0.45 0.01" pos="0.005 0 0.74" material="shelf_board"/>
      <geom class="visual" size="0.19 0.45 0.01" pos="0.005 0 1.14" material="shelf_board"/>
      <geom name="board0_geom" class="collision" size="0.19 0.45 0.01" pos="0.005 0 0.34"/>
      <geom name="board1_geom" class="collision" size="0.19 0.45 0.01" pos="0.005 0 0.74"/>
      <geom name="board2_geom" class="collision" size="0.19 0.45 0.01" pos="0.005 0 1.14"/>
      <site name="board0" pos="0.005 0 0.35" size="0.01" rgba="0 1 0 0"/>
      <site name="board1" pos="0.005 0 0.75" size="0.01" rgba="0 1 0 0"/>
      <site name="board2" pos="0.005 0 1.15" size="0.01" rgba="0 1 0 0"/>
    </body>
  </worldbody>
</mujoco>
