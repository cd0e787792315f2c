"""sim.grasp."""
