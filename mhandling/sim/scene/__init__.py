"""Scenes: the builder of a scenario's MuJoCo scene (through ``MjSpec``) and the one naming
scheme of generated scenes. See docs/scenes.md."""

from mhandling._compat import moved_names

#: the names of the 0.1 module ``mhandling.sim.scene``, importable from here until 0.3
#: (with a deprecation warning); they live in :mod:`mhandling.sim.scene.builder`
__getattr__ = moved_names(
    __name__,
    dict.fromkeys(
        (
            "EEInfo",
            "GRIPPER_OPEN",
            "OVERLAP_TOL",
            "ObjectInfo",
            "PALLET_LEAD",
            "PEDESTAL_RADIUS",
            "Scene",
            "available_models",
            "available_objects",
            "build_scene",
            "check_scene",
            "entity_of",
            "geom_entity",
            "model_of",
            "models_dir",
            "mujoco_warnings_as_errors",
            "raise_on_warnings",
        ),
        "mhandling.sim.scene.builder",
    ),
)
