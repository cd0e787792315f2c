"""sim.scene."""
