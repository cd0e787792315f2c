"""sim.kinematics."""
