# The original framework's "simple factory" (dual_manipulation): two KUKA arms with hands, one
# mobile robot that carries objects without grasping them, and a table; five workspaces in a
# chain, ws1 to ws5, with the reachability of the original: arm1 {ws1, ws2}, arm2 {ws4, ws5},
# mobile {ws2, ws3, ws4}, table {ws1, ws5}. Objects start on the table in ws1 and end on it in
# ws5. Workspaces are listed, with their reachability, rather than derived. Each arm stands on a
# 0.45 m pedestal midway between its two workspaces, 0.3 m in front of the line, so that it
# reaches every slot of the table ends pointing straight down (the ball's grasp centre is only
# 4 cm above the table).
format: mhandling-scenario/1
name: simple_factory
description: The original framework's simple factory, a chain of five workspaces.

object_types:
  cylinder:
    model: cylinder
    grasps: {top: [top], side: [side], bottom: [bottom]}
  ball:
    model: ball
    grasps: {upper: [upper], lower: [lower]}
  box:
    model: box
    grasps: {top: [top], side: [side], bottom: [bottom]}

end_effectors:
  - name: table
    kind: table
    model: table
    base: [[-2.0, 0.0, 0.0, 90], [2.0, 0.0, 0.0, 90]]   # one table, two ends
    capacity: 6
    reach:
      - {min: [-2.3, -0.3, 0.75], max: [-1.7, 0.3, 0.95]}
      - {min: [1.7, -0.3, 0.75], max: [2.3, 0.3, 0.95]}
    grasps: {cylinder: [bottom], ball: [lower], box: [bottom]}
  - name: arm1
    kind: arm
    model: kuka_lwr4
    base: [-1.5, -0.3, 0.45, 90]
    speed: 0.5
    home: ws2
    reach:
      - {min: [-2.3, -0.3, 0.6], max: [-0.7, 0.3, 1.3]}
    grasps: {cylinder: [top, side], ball: [upper], box: [top, side]}
  - name: mobile
    kind: mobile
    model: mobile_lift
    base: [0.0, 0.0, 0.0, 90]
    speed: 0.6
    home: ws3
    reach:
      - {min: [-1.3, -1.0, 0.75], max: [1.3, 1.0, 0.95]}
    grasps: {cylinder: [bottom], ball: [lower], box: [bottom]}
  - name: arm2
    kind: arm
    model: kuka_lwr4
    base: [1.5, -0.3, 0.45, 90]
    speed: 0.5
    home: ws4
    reach:
      - {min: [0.7, -0.3, 0.6], max: [2.3, 0.3, 1.3]}
    grasps: {cylinder: [top, side], ball: [upper], box: [top, side]}

workspaces:
  - {name: ws1, region: {min: [-2.2, -0.2, 0.75], max: [-1.8, 0.2, 0.95]}, reached_by: [table, arm1]}
  - {name: ws2, region: {min: [-1.2, -0.2, 0.75], max: [-0.8, 0.2, 0.95]}, reached_by: [arm1, mobile]}
  - {name: ws3, region: {min: [-0.2, -0.2, 0.75], max: [0.2, 0.2, 0.95]}, reached_by: [mobile]}
  - {name: ws4, region: {min: [0.8, -0.2, 0.75], max: [1.2, 0.2, 0.95]}, reached_by: [arm2, mobile]}
  - {name: ws5, region: {min: [1.8, -0.2, 0.75], max: [2.2, 0.2, 0.95]}, reached_by: [table, arm2]}

objects:
  - {name: cylinder, type: cylinder, release: 0, initial: {ee: table, grasp: bottom, workspace: ws1}, goal: {ee: table, grasp: bottom, workspace: ws5}}
  - {name: ball, type: ball, release: 0, initial: {ee: table, grasp: lower, workspace: ws1}, goal: {ee: table, grasp: lower, workspace: ws5}}
  - {name: box, type: box, release: 0, initial: {ee: table, grasp: bottom, workspace: ws1}, goal: {ee: table, grasp: bottom, workspace: ws5}}
