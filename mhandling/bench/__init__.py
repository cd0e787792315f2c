"""Every benchmark and its tables (``mhandling bench``): planning, simulation, environments,
motions and runs. See docs/benchmarks.md."""
