# The paper's Fig. 3 and 5: a dual-arm setup in front of a table. The reachable regions of the
# two arms and of the table are approximated by cuboids; their intersections are the three
# workspaces, derived here rather than listed: w1 (table and right arm), w2 (table and both
# arms), w3 (table and left arm). Three objects cross the table, one of them turned upside
# down on its way. The objects stand in a row 0.65 m in front of the arms, where an LWR on the
# table edge points straight down at them without folding its elbow to the limit; the cuboids
# reach 0.5 m above the table top, so that an object held in the air (its grasp point at the
# workspace's centre, 0.25 m above the top) leaves room under it for a hand coming from below.
# Turning a cylinder over takes a side grasp whose pose in the object's frame is the same when
# it is taken and when it is put down (a rigid grasp does not slide): the side grasp's approach
# is given in the object's frame, towards +y (away from the arms) and 25 degrees towards the
# object's top, 4 cm above its bottom (clear of a top grasp's fingers). Upright, that hand
# comes from below, so the left arm takes the cylinder in the air from the right arm's top
# grasp in w2; flipped (a half turn about y, the axis the arms reach along), it comes down at
# 25 degrees towards the table, wrist above the table top, and sets the cylinder down in w3.
# The box's side grasp (4 cm above its bottom, 35 degrees down from the horizontal, from the
# arm's base) is not used to turn it over.
format: mhandling-scenario/1
name: dual_arm_table
description: Fig. 3 and 5 of the paper, two arms and a table with three derived workspaces.

object_types:
  cylinder:
    model: cylinder
    grasps: {top: [top], side: [side], upright: [bottom], flipped: [top]}
    orientations: {flipped: [0, 180, 0]}
    approaches:
      side: {point: [0, 0, 0.04], direction: [0, 0.9063, 0.4226], closing: [1, 0, 0]}
  box:
    model: box
    grasps: {top: [top], side: [side], upright: [bottom]}
    approaches: {side: {point: [0, 0, 0.04], tilt: 35}}

end_effectors:
  - name: table
    kind: table
    model: table
    base: [0.0, 0.0, 0.0, 0]
    capacity: 4
    reach:
      - {min: [-0.6, -0.4, 0.75], max: [0.6, 0.4, 1.25]}
    grasps: {cylinder: [upright, flipped], box: [upright]}
  - name: right_arm
    kind: arm
    model: kuka_lwr4
    base: [0.35, -0.6, 0.75, 90]
    speed: 0.5
    home: [0.4, 0.0, 0.9]
    reach:
      - {min: [-0.15, -0.4, 0.75], max: [0.6, 0.4, 1.25]}
    grasps: {cylinder: [top, side], box: [top, side]}
  - name: left_arm
    kind: arm
    model: kuka_lwr4
    base: [-0.35, -0.6, 0.75, 90]
    speed: 0.5
    home: [-0.4, 0.0, 0.9]
    reach:
      - {min: [-0.6, -0.4, 0.75], max: [0.15, 0.4, 1.25]}
    grasps: {cylinder: [top, side], box: [top, side]}

workspaces:
  derive: true
  names: {w1: [0.4, 0.0, 0.9], w2: [0.0, 0.0, 0.9], w3: [-0.4, 0.0, 0.9]}

objects:
  - name: cylinder_upright
    type: cylinder
    release: 0
    initial: {ee: table, grasp: upright, position: [0.56, 0.05, 0.82]}
    goal: {ee: table, grasp: upright, position: [-0.56, 0.05, 0.82]}
  - name: cylinder_flipped
    type: cylinder
    release: 1
    initial: {ee: table, grasp: upright, position: [0.38, 0.05, 0.82]}
    goal: {ee: table, grasp: flipped, position: [-0.38, 0.05, 0.82]}
  - name: box
    type: box
    release: 2
    initial: {ee: table, grasp: upright, position: [-0.2, 0.05, 0.8]}
    goal: {ee: table, grasp: upright, position: [0.2, 0.05, 0.8]}
