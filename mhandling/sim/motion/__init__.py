"""sim.motion."""
