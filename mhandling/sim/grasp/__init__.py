"""Grasps: object poses, grasp poses, the conversion of plan steps into poses and joint
configurations, and the planner's kinematic checker. See docs/conversion.md."""
