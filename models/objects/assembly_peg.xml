<mujoco model="assembly_peg">
  <!--
    Assembly peg (Fig. 10): an L-shaped part from two boxes, 3 cm square section: a 0.10 m
    stem along z and a leg along +x at the top end of the stem, reaching 0.03 m beyond the
    stem's face; about 0.094 kg (density 800). The leg is that short so that the peg can
    stand upright on the stem's 3 cm foot: its centre of mass lies 6.9 mm from the stem's axis
    towards the leg, 8.1 mm inside the foot's edge, 58 mm up (it tips only when tilted by
    more than 8 degrees). Body frame at the centre of the stem's bottom face, i.e. the frame
    that must coincide with the socket's peg_target site when the parts are assembled.
    Usually placed lying flat (stem horizontal), so it must be turned upright before
    insertion. grasp_centre at the middle of the stem.
  -->
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="assembly_peg">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0"/>
      </default>
      <default class="collision">
        <geom group="3"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="peg_mat" rgba="0.9 0.5 0.15 1"/>
  </asset>

  <worldbody>
    <body name="assembly_peg" childclass="assembly_peg">
      <freejoint name="assembly_peg_joint"/>
      <geom class="visual" type="box" size="0.015 0.015 0.05" pos="0 0 0.05" material="peg_mat"/>
      <geom class="visual" type="box" size="0.015 0.015 0.015" pos="0.03 0 0.085"
        material="peg_mat"/>
      <geom name="peg_stem" class="collision" type="box" size="0.015 0.015 0.05" pos="0 0 0.05"
        density="800"/>
      <geom name="peg_leg" class="collision" type="box" size="0.015 0.015 0.015"
        pos="0.03 0 0.085" density="800"/>
      <site name="grasp_centre" pos="0 0 0.05" size="0.005" rgba="1 1 0 0"/>
    </body>
  </worldbody>
</mujoco>
