"""Kinematics: inverse kinematics with mink and reach cuboids, and the reachability of
workspaces checked against the scene. See docs/conversion.md#inverse-kinematics."""
