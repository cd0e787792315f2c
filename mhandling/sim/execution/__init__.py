"""sim.execution."""
