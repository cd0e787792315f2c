"""Graph plan steps as Cartesian poses and joint configurations (GraphToCartesian).

:mod:`~mhandling.sim.grasp.poses` (object and grasp poses), :mod:`~mhandling.sim.grasp.conversion`
(step conversion), :mod:`~mhandling.sim.grasp.checker` (the kinematic checker the planner
calls), :mod:`~mhandling.sim.grasp.context` (what they need of a scene). The names of the former
module ``mhandling.sim.cartesian`` are importable from here until 0.3, with a deprecation
warning.
"""

from mhandling._compat import moved_names

_CONTEXT, _POSES = "mhandling.sim.grasp.context", "mhandling.sim.grasp.poses"
_CONVERSION, _CHECKER = "mhandling.sim.grasp.conversion", "mhandling.sim.grasp.checker"

__getattr__ = moved_names(
    __name__,
    {
        "AXISYMMETRIC_MODELS": _POSES,
        "Approach": _POSES,
        "BASE_PENETRATION": _CONVERSION,
        "CARRY_CLEARANCE": _POSES,
        "EEConfig": _CONVERSION,
        "FINGER_CLEARANCE": _CONVERSION,
        "FINGER_INNER": _CONVERSION,
        "FINGER_THICKNESS": _CONVERSION,
        "KinematicChecker": _CHECKER,
        "PLACE_LIFT": _CONVERSION,
        "POS_TOL": _CONVERSION,
        "Pose": _POSES,
        "Quat": _POSES,
        "RESTING_MARGIN": _CONTEXT,
        "REST_GAP": _POSES,
        "RETREAT": _CONVERSION,
        "RETREAT_LIFTS": _CONVERSION,
        "RETREAT_SAMPLES": _CONVERSION,
        "ROT_TOL": _CONVERSION,
        "Rejection": _CHECKER,
        "SIDE_FACES": _POSES,
        "SLOT_SPACING": _POSES,
        "StepConversion": _CONVERSION,
        "TOP_FACES": _POSES,
        "Vec3": _POSES,
        "approach_of": _POSES,
        "convert_plan": _CHECKER,
        "convert_step": _CONVERSION,
        "domain_of": "mhandling.io.inputs",
        "failed_conversions": _CHECKER,
        "goal_pose": _POSES,
        "grasp_point": _POSES,
        "grasp_pose": _POSES,
        "initial_pose": _POSES,
        "make_checker": _CHECKER,
        "object_pose": _POSES,
        "plan_with_kinematics": "mhandling.pipeline",
        "slot_xy": _POSES,
    },
)
