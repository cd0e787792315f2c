"""The one naming scheme of generated scenes: scenario entities to MJCF names.

Every model is attached with a prefix ending in ``/`` (:func:`prefix`), so the names inside a
model keep their meaning. One function per kind of name (:func:`hold_site`,
:func:`arm_joints`, :func:`tcp_site`, :func:`workspace_site`, :func:`grasp_weld`, ...), and the
default model of each kind (:data:`DEFAULT_MODELS`). The table: docs/scenes.md#names.
"""

from __future__ import annotations

#: kind of end-effector -> default model folder under ``models/``
DEFAULT_MODELS: dict[str, str] = {
    "arm": "kuka_lwr4",
    "hand": "kuka_lwr4",
    "mobile": "mobile_base",
    "mobile_manipulator": "mobile_manipulator",
    "table": "table",
    "shelf": "shelf",
    "conveyor": "conveyor",
}

#: model -> (root body, holding site) inside the model file
MODEL_FRAMES: dict[str, tuple[str, str]] = {
    "kuka_lwr4": ("base", "gripper/tcp"),
    "mobile_base": ("mobile_base", "tray"),
    "mobile_lift": ("mobile_base", "tray"),
    "mobile_manipulator": ("mobile_base", "gripper/tcp"),
    "table": ("table", "surface"),
    "shelf": ("shelf", "board1"),
    "conveyor": ("conveyor", "pallet"),
}

ARM_MODELS = {"kuka_lwr4", "mobile_manipulator"}
BASE_MODELS = {"mobile_base", "mobile_lift", "mobile_manipulator"}
SEP = "/"


def prefix(entity: str) -> str:
    return f"{entity}{SEP}"


def root_body(ee: str, model: str) -> str:
    return f"{ee}{SEP}{MODEL_FRAMES[model][0]}"


def hold_site(ee: str, model: str) -> str:
    """The site where end-effector ``ee`` holds or carries objects."""
    return f"{ee}{SEP}{MODEL_FRAMES[model][1]}"


def arm_joints(ee: str) -> list[str]:
    return [f"{ee}{SEP}joint{i}" for i in range(1, 8)]


def arm_actuators(ee: str) -> list[str]:
    return [f"{ee}{SEP}actuator{i}" for i in range(1, 8)]


def base_joints(ee: str) -> list[str]:
    return [f"{ee}{SEP}base_x", f"{ee}{SEP}base_y", f"{ee}{SEP}base_yaw"]


def gripper_prefix(ee: str) -> str:
    return f"{ee}{SEP}gripper{SEP}"


def tcp_site(ee: str) -> str:
    return f"{gripper_prefix(ee)}tcp"


def pedestal(ee: str) -> str:
    return f"{ee}{SEP}pedestal"


def workspace_site(ws: str) -> str:
    return f"ws{SEP}{ws}"


def object_body(obj: str, model: str) -> str:
    return f"{obj}{SEP}{model}"


def object_joint(obj: str, model: str) -> str:
    return f"{obj}{SEP}{model}_joint"


def grasp_weld(obj: str, ee: str) -> str:
    return f"grasp{SEP}{obj}{SEP}{ee}"


OVERVIEW_CAMERA = "overview"
