"""Collision-free motions of a scene's robots.

:mod:`~mhandling.sim.motion.paths` (paths, trajectories, time parameterisation),
:mod:`~mhandling.sim.motion.validity` (the collision check of an arm),
:mod:`~mhandling.sim.motion.arm` (arm planning with OMPL), :mod:`~mhandling.sim.motion.grid`
(the floor's occupancy grid), :mod:`~mhandling.sim.motion.base` (mobile-base planning),
:mod:`~mhandling.sim.motion.sampling` (OMPL plumbing), :mod:`~mhandling.sim.motion.errors`.
The names of the former module ``mhandling.sim.motion`` are importable from here until 0.3,
with a deprecation warning.
"""

from mhandling._compat import moved_names

_ARM, _BASE, _GRID = (
    "mhandling.sim.motion.arm",
    "mhandling.sim.motion.base",
    "mhandling.sim.motion.grid",
)
_PATHS, _VALIDITY = "mhandling.sim.motion.paths", "mhandling.sim.motion.validity"
_BENCH = "mhandling.bench.motion"

__getattr__ = moved_names(
    __name__,
    {
        "ARM_AMAX": _PATHS,
        "ARM_RAMP_TIME": _PATHS,
        "ARM_SPEED_FRACTION": _PATHS,
        "ARM_VMAX": _PATHS,
        "ArmValidity": _VALIDITY,
        "BASE_AMAX": _PATHS,
        "BASE_HEADROOM": _BASE,
        "BASE_VMAX": _PATHS,
        "BASE_Z_BAND": _GRID,
        "FloorShape": _GRID,
        "Footprint": _BASE,
        "GRID_MARGIN": _GRID,
        "JointPath": _PATHS,
        "LWR4_MAX_SPEED_DEG": _PATHS,
        "MotionBench": _BENCH,
        "MotionError": "mhandling.sim.motion.errors",
        "OccupancyGrid": _GRID,
        "Planner": _ARM,
        "QUICK_STEP": _ARM,
        "SEGMENT_MARGIN": _VALIDITY,
        "TARGET_PLAN_MS": _BENCH,
        "Trajectory": _PATHS,
        "arm_queries": _BENCH,
        "base_footprint": _BASE,
        "bench_motion": _BENCH,
        "bundled_scenes": _BENCH,
        "check_cost_table": _BENCH,
        "check_costs": _BENCH,
        "collision_model": _VALIDITY,
        "default_limits": _PATHS,
        "gripper_geoms": "mhandling.sim.collision",
        "motion_table": _BENCH,
        "plan_arm": _ARM,
        "plan_base": _BASE,
        "time_parameterize": _PATHS,
    },
)
