"""What the conversions need of one scene, worked out once and cached per scene.

Joint addresses, the home configuration, object geometry, collision pairs of the arms, the
objects resting in each workspace and a scratch ``MjData`` (:func:`_ctx`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from mhandling.io.scenario import ObjectEntry
from mhandling.sim.kinematics.ik import arm_collision_pairs, collision_geoms
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import EEInfo, Scene

if TYPE_CHECKING:
    from mhandling.sim.grasp.poses import Pose


#: an object rests in a workspace when its body origin is within the region grown by this [m]
RESTING_MARGIN = 0.05


class _Context:
    """What the conversions need of one scene, worked out once: joint addresses, the home
    configuration, object geometry, a scratch ``MjData``."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        model = scene.model
        self.model = model
        self.home = scene.data_at_home()
        self.data = mujoco.MjData(model)
        self.sc = scene.scenario
        self.entries: dict[str, ObjectEntry] = {o.name: o for o in self.sc.objects}
        self.obj_qadr = {
            o: int(model.jnt_qposadr[model.joint(info.joint).id])
            for o, info in scene.objects.items()
        }
        self.obj_body = {o: int(model.body(info.body).id) for o, info in scene.objects.items()}
        self.grasp_local = {
            o: np.asarray(model.site(f"{names.prefix(o)}grasp_centre").pos, dtype=float).copy()
            for o in scene.objects
        }
        self.obj_geoms: dict[str, list[int]] = {}
        for o, b in self.obj_body.items():
            self.obj_geoms[o] = [
                g
                for g in range(model.ngeom)
                if int(model.geom_bodyid[g]) == b
                and (model.geom_contype[g] or model.geom_conaffinity[g])
            ]
        self.home_obj_pos = {o: self.home.xpos[b].copy() for o, b in self.obj_body.items()}
        self.pairs: dict[str, list[tuple[list[str | int], list[str | int]]]] = {}
        self.fingers: dict[str, tuple[int, int]] = {}
        self.base_adr: dict[str, tuple[int, int, int]] = {}
        self.tray_offset: dict[str, np.ndarray] = {}
        for e, info in scene.end_effectors.items():
            if info.model in names.ARM_MODELS:
                g = names.gripper_prefix(e)
                self.fingers[e] = (
                    int(model.joint(f"{g}left_finger_joint").qposadr[0]),
                    int(model.joint(f"{g}right_finger_joint").qposadr[0]),
                )
            if info.model in names.BASE_MODELS:
                adr = tuple(int(model.joint(j).qposadr[0]) for j in names.base_joints(e))
                self.base_adr[e] = (adr[0], adr[1], adr[2])
                tray = f"{names.prefix(e)}tray"
                if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, tray) >= 0:
                    self.tray_offset[e] = (
                        self.home.site(tray).xpos[:2] - self.home.qpos[[adr[0], adr[1]]]
                    )
        self.subtree: dict[str, np.ndarray] = {}

    # -- scene facts

    def info(self, ee: str) -> EEInfo:
        return self.scene.end_effectors[ee]

    def object_model(self, obj: str) -> str:
        return self.scene.objects[obj].model

    def object_type(self, obj: str) -> str:
        return self.entries[obj].type

    def self_pairs(
        self, ee: str, others: Sequence[str] = ()
    ) -> list[tuple[list[str | int], list[str | int]]]:
        """Collision pairs for :func:`solve_ik`: the arm against itself and against the
        geoms of the end-effectors ``others`` (another arm in a hand-over)."""
        key = ee if not others else f"{ee}|{'|'.join(others)}"
        if key not in self.pairs:
            obstacles = [g for o in others for g in collision_geoms(self.model, names.prefix(o))]
            self.pairs[key] = arm_collision_pairs(self.model, names.prefix(ee), obstacles)
        return self.pairs[key]

    def mask(self, ee: str) -> np.ndarray:
        """Bodies of ``ee`` (the subtree of each of its root bodies)."""
        if ee not in self.subtree:
            m = self.model
            mask = np.zeros(m.nbody, dtype=bool)
            prefix = names.prefix(ee)
            for b in range(1, m.nbody):
                name = m.body(b).name
                mask[b] = name.startswith(prefix) or bool(mask[int(m.body_parentid[b])])
            self.subtree[ee] = mask
        return self.subtree[ee]

    def roaming(self, ee: str) -> bool:
        """Whether ``ee`` drives about without holding actively: a mobile robot or a pallet."""
        info = self.info(ee)
        return not info.active and (info.model in names.BASE_MODELS or info.model == "conveyor")

    def roaming_names(self, exclude: Iterable[str]) -> list[str]:
        """Name prefixes (for ``allowed_contacts``) of the roaming parts of the end-effectors
        not in ``exclude``: whole mobile robots, the pallet of a conveyor."""
        out = []
        skip = set(exclude)
        for e, info in self.scene.end_effectors.items():
            if e in skip or not self.roaming(e):
                continue
            out.append(f"{names.prefix(e)}pallet" if info.model == "conveyor" else names.prefix(e))
        return out

    def resting_in(self, ws: str) -> list[str]:
        """Objects whose initial pose lies in workspace ``ws`` (its region grown by
        :data:`RESTING_MARGIN`)."""
        box = self.sc.workspace(ws).box.grown(RESTING_MARGIN)
        out = []
        for o, p in self.home_obj_pos.items():
            lo, hi = box.lo, box.hi
            if lo[0] <= p[0] <= hi[0] and lo[1] <= p[1] <= hi[1] and lo[2] - 0.3 <= p[2] <= hi[2]:
                out.append(o)
        return out

    # -- data

    def reset(self) -> mujoco.MjData:
        """The scratch data at the home configuration, kinematics done."""
        d = self.data
        d.qpos[:] = self.home.qpos
        d.eq_active[:] = 0
        mujoco.mj_kinematics(self.model, d)
        return d

    def place_object(self, data: mujoco.MjData, obj: str, pose: Pose) -> None:
        adr = self.obj_qadr[obj]
        data.qpos[adr : adr + 3] = pose.position
        data.qpos[adr + 3 : adr + 7] = pose.quaternion
        mujoco.mj_kinematics(self.model, data)


_CONTEXTS: dict[int, tuple[Scene, _Context]] = {}


def _ctx(scene: Scene) -> _Context:
    entry = _CONTEXTS.get(id(scene))
    if entry is not None and entry[0] is scene and entry[1].model is scene.model:
        return entry[1]
    while len(_CONTEXTS) >= 8:
        _CONTEXTS.pop(next(iter(_CONTEXTS)))
    ctx = _Context(scene)
    _CONTEXTS[id(scene)] = (scene, ctx)
    return ctx
