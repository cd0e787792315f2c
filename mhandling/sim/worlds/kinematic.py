"""How the state of a scene changes during execution: the executor's kinematic world.

:class:`KinematicWorld` is the paper's kinematic simulation: joints set along their
trajectories, ``mj_forward``, and objects placed by their free joint so that they follow their
:class:`Holder`. It satisfies :class:`~mhandling.sim.worlds.protocol.World`, as the physics
world does. Lengths in metres, times in seconds. See docs/execution.md#grasps-and-releases.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from mhandling.sim.collision import PENETRATION
from mhandling.sim.grasp.poses import Pose
from mhandling.sim.scene.builder import Scene


@dataclass
class Holder:
    """Where an object is attached: an end-effector's site and the object's pose relative to it."""

    ee: str
    site: int
    rel_pos: np.ndarray
    rel_mat: np.ndarray


@dataclass
class KinematicWorld:
    """Joints set directly, objects carried by setting their free joints (no dynamics).

    The :class:`~mhandling.sim.execution.executor.Executor` decides what moves and when; the
    world applies it at every control step. A held object follows its holder (an arm's
    holding frame ``tcp``, a passive holder's surface frame) with the relative pose it had
    when taken.

    Attributes:
        scene: The scene.
        data: Its state (positions computed after :meth:`step`).
        holders: Per object, where it is attached.
    """

    scene: Scene
    data: mujoco.MjData
    holders: dict[str, Holder] = field(default_factory=dict)

    #: the world's name in reports (``mode``)
    mode = "kinematic"
    #: contacts deeper than this [m] are collisions (:meth:`step_contacts`)
    penetration = PENETRATION

    # ---- reading the state

    def object_pose(self, obj: str) -> Pose:
        """The object's pose now."""
        b = self.scene.model.body(self.scene.objects[obj].body).id
        return Pose.of(self.data.xpos[b], self.data.xquat[b])

    def holder_of(self, obj: str) -> str | None:
        """The end-effector the object is attached to, or None."""
        h = self.holders.get(obj)
        return None if h is None else h.ee

    def joint_positions(self, qadr: tuple[int, ...]) -> np.ndarray:
        """The current values of the joints at ``qadr`` (rad or m)."""
        return np.array([self.data.qpos[i] for i in qadr])

    def step_contacts(self) -> list[tuple[int, int, float]]:
        """The geom pairs touching deeper than :attr:`penetration` after the last
        :meth:`step`: ``(geom1, geom2, dist)``, ``dist`` [m] negative."""
        con, n = self.data.contact, self.data.ncon
        deep = np.flatnonzero(con.dist[:n] < -self.penetration)
        return [(int(con.geom[i, 0]), int(con.geom[i, 1]), float(con.dist[i])) for i in deep]

    def check_grasp(self, obj: str, ee: str, point: np.ndarray | None = None) -> None:
        """Every grasp reaches here: the arm's configuration is the conversion's."""
        del obj, ee, point

    # ---- changing it

    def attach(self, obj: str, ee: str, pose: Pose) -> None:
        """Attach ``obj`` at ``pose`` to ``ee``'s holding site (positions must be up to date)."""
        site = self.scene.model.site(self.scene.end_effectors[ee].hold_site).id
        p, r = self._site_frame(site)
        self.holders[obj] = Holder(ee, site, r.T @ (pose.pos - p), r.T @ pose.matrix)
        self._place(obj, pose)

    def approach(self, obj: str, ee: str) -> None:
        """Nothing to do: objects are placed, not touched."""
        del obj, ee

    def set_joints(self, qadr: tuple[int, ...], q: np.ndarray, qdot: np.ndarray) -> None:
        """Command joints at ``qadr`` to positions ``q`` (velocities ``qdot``) for this step."""
        del qdot  # a kinematic world goes there directly
        for i, v in zip(qadr, q, strict=True):
            self.data.qpos[i] = v

    def step(self, dt: float) -> None:
        """Advance by ``dt`` [s]: here, compute positions for the joints just set."""
        del dt
        self.forward()

    def forward(self) -> None:
        """Compute positions, carried objects included, and contacts."""
        mujoco.mj_kinematics(self.scene.model, self.data)
        for obj, h in self.holders.items():
            p, r = self._site_frame(h.site)
            self._place(obj, Pose.of(p + r @ h.rel_pos, r @ h.rel_mat))
        mujoco.mj_forward(self.scene.model, self.data)

    def settle(self, dt: float = 0.02) -> float:
        """Nothing comes to rest without dynamics: no time taken."""
        del dt
        return 0.0

    # ---- internals

    def _site_frame(self, site: int) -> tuple[np.ndarray, np.ndarray]:
        return self.data.site_xpos[site].copy(), self.data.site_xmat[site].reshape(3, 3).copy()

    def _place(self, obj: str, pose: Pose) -> None:
        m = self.scene.model
        a = int(m.jnt_qposadr[m.joint(self.scene.objects[obj].joint).id])
        self.data.qpos[a : a + 3] = pose.pos
        self.data.qpos[a + 3 : a + 7] = pose.quaternion


def snapshot(scene: Scene, data: mujoco.MjData) -> mujoco.MjData:
    """A copy of ``data``'s positions in a fresh ``MjData``, forward kinematics done (to plan
    motions against the scene as it stands without touching the running state)."""
    view = mujoco.MjData(scene.model)
    view.qpos[:] = data.qpos
    mujoco.mj_forward(scene.model, view)
    return view
