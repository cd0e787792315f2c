"""The one naming scheme of generated scenes: scenario entities to MJCF names.

Every model is attached with a prefix ending in ``/``, so the names inside a model keep their
meaning: end-effector ``KL`` (a ``kuka_lwr4``) has bodies ``KL/base`` ... ``KL/link7``, joints
``KL/joint1`` ... ``KL/joint7``, actuators ``KL/actuator1`` ..., and its gripper
``KL/gripper/...``. Objects are prefixed with their own name, workspaces become sites ``ws/W``.

=====================  =========================================================
scenario entity        MJCF name
=====================  =========================================================
end-effector ``E``     prefix ``E/``; root body ``E/<model root body>``
holding frame of E     site :func:`hold_site` (where an object sits or is held)
arm joints             ``E/joint1`` ... ``E/joint7`` (:func:`arm_joints`)
mobile base joints     ``E/base_x``, ``E/base_y``, ``E/base_yaw`` (:func:`base_joints`)
gripper of an arm      prefix ``E/gripper/``; tool centre point ``E/gripper/tcp``
conveyor pallet joint  ``E/pallet_slide``
arm pedestal           geom ``E/pedestal`` (static, in the world body)
workspace ``W``        site ``ws/W``: a box at the workspace's region (group 5, no contact)
object ``O``           prefix ``O/``; body ``O/<model>``, free joint ``O/<model>_joint``,
                       site ``O/grasp_centre``
grasp weld             equality ``grasp/O/E`` (object O held by active end-effector E;
                       inactive until a grasp switches it on)
overview camera        camera ``overview``
=====================  =========================================================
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
