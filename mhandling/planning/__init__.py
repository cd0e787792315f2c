"""The planning core, without MuJoCo: the domain and its state graphs, timelines, the searches,
queue planning and orders, CP-SAT, lower bounds, generated factories, and
:func:`~mhandling.planning.solve.solve`, the one planning entry point."""
