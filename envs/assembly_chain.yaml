# A supply chain of five KUKA LWR arms along a line, with a conveyor belt beside them (the
# scenario of the paper's reference [10], here with a queue of five objects). Objects go from
# the input table to the output table, handed from arm to arm above the line (workspaces
# handKL) or put on the belt's pallet (workspaces beltK), which only carries them forward.
# Neighbouring arms can hand over a cylinder, a box or a pitcher (grasps on disjoint faces),
# but not the ball, which both hands hold from above: the ball has to ride the belt.
# The layout fits the KUKA LWR4 (0.79 m from shoulder to wrist): the arms stand 1.2 m apart on
# 0.5 m pedestals, so that a hand-over point on the line midway between two arms is 0.62 m
# from both (far enough for a side grasp, near enough for a top grasp); the belt runs 0.45 m in
# front of the arms, inside the reach of their home posture, whose grippers hang beyond it; the
# tables' working ends are 0.5 m from the outer arms. Grasps hold the parts at points of their
# own, so that two hands do not meet in a hand-over.
format: mhandling-scenario/1
name: assembly_chain
description: Five KUKA arms and a conveyor belt hand objects down a line (the paper's reference [10]).
object_types:
  cylinder:
    model: cylinder
    grasps:
      top: [top]
      side: [side]
      bottom: [bottom]
    approaches:
      top: {point: [0, 0, 0.11]}
      side: {point: [0, 0, 0.065]}
  ball:
    model: ball
    grasps:
      upper: [upper]
      lower: [lower]
  box:
    model: box
    grasps:
      top: [top]
      side: [side]
      bottom: [bottom]
    approaches:
      top: {point: [0, 0, 0.08]}
      side: {point: [0, 0, 0.04]}
  pitcher:
    model: pitcher
    grasps:
      handle: [handle]
      rim: [rim]
      bottom: [bottom]
    approaches:
      handle: {direction: [-1, 0, 0], closing: [0, 1, 0]}
      rim: {point: [0, 0.062, 0.18], closing: [0, 1, 0]}
end_effectors:
- name: input_table
  kind: table
  model: table
  base: [-3.35, 0.0, 0.0, 0]
  capacity: 5
  reach:
  - min: [-3.95, -0.4, 0.75]
    max: [-2.75, 0.4, 0.95]
  grasps:
    cylinder: [bottom]
    ball: [lower]
    box: [bottom]
    pitcher: [bottom]
- name: arm1
  kind: arm
  model: kuka_lwr4
  base: [-2.40, -0.15, 0.8, 90]
  speed: 0.5
  home: hand12
  reach:
  - min: [-3.25, -0.5, 0.6]
    max: [-1.55, 0.8, 1.6]
  grasps:
    cylinder: [top, side]
    ball: [upper]
    box: [top, side]
    pitcher: [handle, rim]
- name: arm2
  kind: arm
  model: kuka_lwr4
  base: [-1.20, -0.15, 0.8, 90]
  speed: 0.5
  home: hand23
  reach:
  - min: [-2.05, -0.5, 0.6]
    max: [-0.35, 0.8, 1.6]
  grasps:
    cylinder: [top, side]
    ball: [upper]
    box: [top, side]
    pitcher: [handle, rim]
- name: arm3
  kind: arm
  model: kuka_lwr4
  base: [0.00, -0.15, 0.8, 90]
  speed: 0.5
  home: hand34
  reach:
  - min: [-0.85, -0.5, 0.6]
    max: [0.85, 0.8, 1.6]
  grasps:
    cylinder: [top, side]
    ball: [upper]
    box: [top, side]
    pitcher: [handle, rim]
- name: arm4
  kind: arm
  model: kuka_lwr4
  base: [1.20, -0.15, 0.8, 90]
  speed: 0.5
  home: hand45
  reach:
  - min: [0.35, -0.5, 0.6]
    max: [2.05, 0.8, 1.6]
  grasps:
    cylinder: [top, side]
    ball: [upper]
    box: [top, side]
    pitcher: [handle, rim]
- name: arm5
  kind: arm
  model: kuka_lwr4
  base: [2.40, -0.15, 0.8, 90]
  speed: 0.5
  home: output
  reach:
  - min: [1.55, -0.5, 0.6]
    max: [3.25, 0.8, 1.6]
  grasps:
    cylinder: [top, side]
    ball: [upper]
    box: [top, side]
    pitcher: [handle, rim]
- name: conveyor
  kind: conveyor
  model: conveyor
  base: [0.0, 0.3, 0.0, 0]
  length: 5.2  # m, so that the pallet travels past every arm
  capacity: 1
  speed: 0.4
  move_overhead: 0.3
  home: belt1
  reach:
  - min: [-2.60, 0.10, 0.75]
    max: [2.60, 0.50, 0.95]
  routes:
  - [belt1, belt2]
  - [belt1, belt3]
  - [belt1, belt4]
  - [belt1, belt5]
  - [belt2, belt3]
  - [belt2, belt4]
  - [belt2, belt5]
  - [belt3, belt4]
  - [belt3, belt5]
  - [belt4, belt5]
  grasps:
    cylinder: [bottom]
    ball: [lower]
    box: [bottom]
    pitcher: [bottom]
- name: output_table
  kind: table
  model: table
  base: [3.35, 0.0, 0.0, 0]
  capacity: 5
  reach:
  - min: [2.75, -0.4, 0.75]
    max: [3.95, 0.4, 0.95]
  grasps:
    cylinder: [bottom]
    ball: [lower]
    box: [bottom]
    pitcher: [bottom]
workspaces:
- name: input
  region:
    min: [-3.10, -0.35, 0.75]
    max: [-2.80, 0.35, 0.95]
  reached_by: [input_table, arm1]
- name: belt1
  region:
    min: [-2.55, 0.20, 0.75]
    max: [-2.25, 0.40, 0.95]
  reached_by: [arm1, conveyor]
- name: hand12
  region:
    min: [-1.95, -0.15, 1.15]
    max: [-1.65, 0.15, 1.35]
  reached_by: [arm1, arm2]
- name: belt2
  region:
    min: [-1.35, 0.20, 0.75]
    max: [-1.05, 0.40, 0.95]
  reached_by: [arm2, conveyor]
- name: hand23
  region:
    min: [-0.75, -0.15, 1.15]
    max: [-0.45, 0.15, 1.35]
  reached_by: [arm2, arm3]
- name: belt3
  region:
    min: [-0.15, 0.20, 0.75]
    max: [0.15, 0.40, 0.95]
  reached_by: [arm3, conveyor]
- name: hand34
  region:
    min: [0.45, -0.15, 1.15]
    max: [0.75, 0.15, 1.35]
  reached_by: [arm3, arm4]
- name: belt4
  region:
    min: [1.05, 0.20, 0.75]
    max: [1.35, 0.40, 0.95]
  reached_by: [arm4, conveyor]
- name: hand45
  region:
    min: [1.65, -0.15, 1.15]
    max: [1.95, 0.15, 1.35]
  reached_by: [arm4, arm5]
- name: belt5
  region:
    min: [2.25, 0.20, 0.75]
    max: [2.55, 0.40, 0.95]
  reached_by: [arm5, conveyor]
- name: output
  region:
    min: [2.80, -0.35, 0.75]
    max: [3.10, 0.35, 0.95]
  reached_by: [output_table, arm5]
objects:
- name: cylinder1
  type: cylinder
  release: 0.0
  initial: {ee: input_table, grasp: bottom, position: [-2.95, -0.15, 0.75]}
  goal: {ee: output_table, grasp: bottom, position: [2.95, -0.15, 0.75]}
- name: ball2
  type: ball
  release: 2.0
  initial: {ee: input_table, grasp: lower, position: [-2.85, -0.30, 0.75]}
  goal: {ee: output_table, grasp: lower, position: [2.85, -0.30, 0.75]}
- name: box3
  type: box
  release: 4.0
  initial: {ee: input_table, grasp: bottom, position: [-2.95, 0.05, 0.75]}
  goal: {ee: output_table, grasp: bottom, position: [2.95, 0.05, 0.75]}
- name: pitcher4
  type: pitcher
  release: 6.0
  initial: {ee: input_table, grasp: bottom, position: [-3.00, 0.30, 0.75]}
  goal: {ee: output_table, grasp: bottom, position: [2.85, 0.20, 0.75]}
- name: cylinder5
  type: cylinder
  release: 8.0
  initial: {ee: input_table, grasp: bottom, position: [-3.00, -0.30, 0.75]}
  goal: {ee: output_table, grasp: bottom, position: [3.00, -0.30, 0.75]}
