"""The :class:`World` protocol: everything the executor asks of a world.

A world applies the executor's decisions to the MuJoCo state at every control step:
:class:`~mhandling.sim.worlds.kinematic.KinematicWorld` sets joints and places objects,
:class:`~mhandling.sim.worlds.physics.PhysicsWorld` drives actuators in MuJoCo's dynamics. Both
implement every method (no-ops where a world has nothing to do); mypy checks it below.

Lengths in metres, times in seconds, angles in radians.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import mujoco
import numpy as np

if TYPE_CHECKING:
    from mhandling.sim.grasp.poses import Pose
    from mhandling.sim.worlds.kinematic import Holder, KinematicWorld
    from mhandling.sim.worlds.physics import PhysicsWorld


class World(Protocol):
    """What the :class:`~mhandling.sim.execution.executor.Executor` needs of a world."""

    #: the world's name in reports (``kinematic`` or ``physics``)
    mode: str
    #: the state advanced by :meth:`step`
    data: mujoco.MjData
    #: per object, where it is attached
    holders: dict[str, Holder]

    # ---- reading the state

    def object_pose(self, obj: str) -> Pose:
        """The object's pose now."""
        ...

    def holder_of(self, obj: str) -> str | None:
        """The end-effector the object is attached to, or None."""
        ...

    def joint_positions(self, qadr: tuple[int, ...]) -> np.ndarray:
        """The current values of the joints at ``qadr`` [rad or m]."""
        ...

    def step_contacts(self) -> list[tuple[int, int, float]]:
        """The geom pairs that touched deeper than the world's collision threshold during the
        last :meth:`step`: ``(geom1, geom2, dist)``, ``dist`` [m] negative."""
        ...

    def check_grasp(self, obj: str, ee: str, point: np.ndarray | None = None) -> None:
        """Raise a :class:`~mhandling.sim.motion.errors.MotionError` when arm ``ee`` cannot
        grasp ``obj`` where both are now (``point``: the grasp's tcp in the object's frame)."""
        ...

    # ---- changing it

    def attach(self, obj: str, ee: str, pose: Pose) -> None:
        """``obj`` is now held by ``ee``, at ``pose`` (positions must be up to date)."""
        ...

    def approach(self, obj: str, ee: str) -> None:
        """Arm ``ee`` starts its move to take ``obj``."""
        ...

    def set_joints(self, qadr: tuple[int, ...], q: np.ndarray, qdot: np.ndarray) -> None:
        """Command the joints at ``qadr`` to ``q`` (velocities ``qdot``) for this step."""
        ...

    def step(self, dt: float) -> None:
        """Advance by ``dt`` [s]."""
        ...

    def forward(self) -> None:
        """Compute positions (carried objects included) and contacts."""
        ...

    def settle(self, dt: float = 0.02) -> float:
        """Let the objects come to rest after the run (control step ``dt`` [s]); returns the
        simulated time taken [s]."""
        ...


if TYPE_CHECKING:  # mypy: both worlds satisfy the protocol

    def _kinematic(world: KinematicWorld) -> World:
        return world

    def _physics(world: PhysicsWorld) -> World:
        return world
