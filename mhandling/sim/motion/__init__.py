"""Motions: paths and their time parameterization, arm planning (OMPL) and base planning on an
occupancy grid. See docs/conversion.md#motions."""
