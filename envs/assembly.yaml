# The paper's Fig. 10: the factory of Fig. 8 (two arms, two mobile robots, two workbenches)
# assembles two parts. Both must be reoriented on their way: the socket and the L-shaped peg
# start lying on their sides and must stand upright on the right workbench, the peg before the
# socket's groove. The reorientation comes out of the graphs: the goal states use other grasps
# than the initial ones, and only some grasp pairs can be exchanged (those that cover disjoint
# faces). The peg is released later so that it arrives second.
# The arms take both parts from above at 45 degrees, from the side of the line where they
# stand, with the fingers across the socket's 9 cm width and across the peg's stem: the
# approaches are given in each part's frame, so that the same grasp comes from above when the
# part lies on the table and from its side when it stands on a tray.
# Ready to insert (setting one part into the other is not modelled): upright, both parts are
# turned by 180 degrees about z, so the socket's groove and the peg's leg both point to -x
# (towards KR), and the peg stands on the groove's axis 0.18 m in front of the hole's axis, on
# the socket's table: the peg's frame is the socket's frame moved by (0.18, 0, 0) in the
# socket's frame, i.e. the socket's peg_target moved by (0.18, 0, -0.01). Lifted above the
# socket (0.11 m tall), moved 0.18 m along the groove's axis and lowered 0.01 m below its
# rest height, the peg sits assembled; standing, its stem is 65 mm clear of the groove's open
# face. The socket stands upright only on the right table: turned this way on a tray, KR
# would have to reach around it from the far side, so M1 carries it lying on its back and KR
# sets it upright.
format: mhandling-scenario/1
name: assembly
description: Fig. 10 of the paper, two parts reoriented on their way to be assembled.

object_types:
  socket:
    model: assembly_socket
    grasps: {top: [top], side: [side], upright: [bottom], lying: [side]}
    orientations: {lying: [-90, 180, -90], upright: [0, 0, 180]}
    approaches:
      top: {direction: [-1, 0, -1], closing: [0, 1, 0], point: [0.07, 0, 0.08]}
  peg:
    model: assembly_peg
    grasps: {top: [top], side: [side], upright: [bottom], lying: [side]}
    orientations: {lying: [90, 0, 0], upright: [0, 0, 180]}
    approaches:
      top: {direction: [0, -1, -1], closing: [1, 0, 0], point: [0, 0.012, 0.03]}

end_effectors:
  - name: table_left
    kind: table
    model: table
    base: [-2.0, 0.0, 0.0, 90]
    capacity: 3
    reach:
      - {min: [-2.4, -0.6, 0.75], max: [-1.6, 0.6, 0.95]}
    grasps: {socket: [upright, lying], peg: [upright, lying]}
  - name: KL
    kind: arm
    model: kuka_lwr4
    base: [-1.5, -0.45, 0.4, 90]
    speed: 0.5
    move_overhead: 0.0
    handling_time: 1.0
    home: left_exchange
    reach:
      - {min: [-2.0, -0.5, 0.6], max: [-1.0, 0.5, 1.3]}
    grasps: {socket: [top, side], peg: [top, side]}
  - name: M1
    kind: mobile
    model: mobile_lift
    base: [-1.25, 0.0, 0.0, 90]
    speed: 0.5
    move_overhead: 0.0
    home: left_exchange
    reach:
      - {min: [-1.45, -1.0, 0.75], max: [1.45, 1.0, 0.95]}
    grasps: {socket: [upright, lying], peg: [upright, lying]}
  - name: M2
    kind: mobile
    model: mobile_lift
    base: [1.25, 0.0, 0.0, 90]
    speed: 0.5
    move_overhead: 0.0
    home: right_exchange
    reach:
      - {min: [-1.45, -1.0, 0.75], max: [1.45, 1.0, 0.95]}
    grasps: {socket: [upright, lying], peg: [upright, lying]}
  - name: KR
    kind: arm
    model: kuka_lwr4
    base: [1.75, -0.25, 0.4, 90]
    speed: 0.5
    move_overhead: 0.0
    handling_time: 1.0
    home: right_exchange
    reach:
      - {min: [1.0, -0.5, 0.6], max: [2.5, 0.5, 1.3]}
    grasps: {socket: [top, side], peg: [top, side]}
  - name: table_right
    kind: table
    model: table
    base: [2.25, 0.0, 0.0, 90]
    capacity: 3
    reach:
      - {min: [1.85, -0.6, 0.75], max: [2.65, 0.6, 0.95]}
    grasps: {socket: [upright, lying], peg: [upright, lying]}

workspaces:
  - {name: left_table, region: {min: [-1.95, -0.2, 0.75], max: [-1.55, 0.2, 0.95]}}
  - {name: left_exchange, region: {min: [-1.45, -0.2, 0.75], max: [-1.05, 0.2, 0.95]}}
  - {name: right_exchange, region: {min: [1.05, -0.2, 0.75], max: [1.45, 0.2, 0.95]}}
  - {name: right_table, region: {min: [2.05, -0.2, 0.75], max: [2.45, 0.2, 0.95]}}

objects:
  - name: socket
    type: socket
    release: 0
    initial: {ee: table_left, grasp: lying, position: [-1.75, -0.1, 0.8]}
    goal: {ee: table_right, grasp: upright, position: [2.30, 0.0, 0.8]}
  - name: peg
    type: peg
    release: 2
    initial: {ee: table_left, grasp: lying, position: [-1.75, 0.1, 0.8]}
    goal: {ee: table_right, grasp: upright, position: [2.12, 0.0, 0.75]}
