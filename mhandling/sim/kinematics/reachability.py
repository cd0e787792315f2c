"""Do a scenario's workspaces agree with its scene?

:func:`check_workspaces` checks that each end-effector reaches the centre of every workspace
the scenario says it reaches (an arm by inverse kinematics, a mobile robot's tray, a table's
surface, a conveyor's belt), one :class:`ReachCheck` per pair; :func:`require_reachable`
raises on the first that fails. Lengths in metres. See docs/scenes.md#reachability.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mhandling.errors import ScenarioError
from mhandling.sim.kinematics.ik import solve_ik
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import EEInfo, Scene

Z_TOL = 0.05  #: [m] slack between a surface and a workspace's z range
SURFACE_MARGIN = 0.02  #: [m] a workspace centre must lie this far inside a surface


@dataclass(frozen=True)
class ReachCheck:
    """One (workspace, end-effector) pair and whether its geometry agrees."""

    workspace: str
    ee: str
    ok: bool
    reason: str = ""
    q: np.ndarray | None = None  #: the configuration that reaches it (arms, mobile robots)


@dataclass(frozen=True)
class _Target:
    """A workspace to reach: its name, centre [m] and z range [m]."""

    ws: str
    centre: np.ndarray
    z_lo: float
    z_hi: float


def check_workspaces(scene: Scene) -> list[ReachCheck]:
    """Check every (workspace, end-effector) pair the scenario declares: the centre of the
    workspace must be reachable in the scene.

    - An arm (or a mobile manipulator, base and arm together): an inverse-kinematics solution
      with mink that puts the tool centre point at the centre, with the gripper pointing
      down, within joint limits and free of collision (objects are ignored: they are there
      to be grasped).
    - A mobile robot with a tray: the robot can stand with its tray under the centre (tray
      height within the workspace's z range, 5 cm tolerance: :data:`Z_TOL`) without touching the
      furniture.
    - A table or shelf: the centre lies over one of its pieces' surface, at a height within
      the workspace's z range.
    - A conveyor belt: the centre lies over the belt within its pallet's travel.

    Returns:
        One :class:`ReachCheck` per pair, saying whether it agrees and why not.
    """
    out = []
    data = scene.data_at_home()
    for ws in scene.scenario.workspaces:
        centre = np.asarray(ws.box.centre)
        for ee in sorted(ws.reached_by):
            info = scene.end_effectors[ee]
            target = _Target(ws.name, centre, ws.box.lo[2], ws.box.hi[2])
            out.append(_check(scene, data, target, info))
    return out


def require_reachable(scene: Scene) -> list[ReachCheck]:
    """:func:`check_workspaces`, raising on the first pair that disagrees.

    Raises:
        ScenarioError: Naming the workspace and the end-effector that does not reach it.
    """
    checks = check_workspaces(scene)
    sc = scene.scenario
    for c in checks:
        if not c.ok:
            index = next(i for i, w in enumerate(sc.workspaces) if w.name == c.workspace)
            centre = [round(v, 3) for v in sc.workspaces[index].box.centre]
            raise ScenarioError(
                sc.source,
                f"workspaces[{index}] ({c.workspace})",
                f"{c.ee} does not reach its centre {centre} in the scene: {c.reason}",
            )
    return checks


def _object_prefixes(scene: Scene) -> list[str]:
    return [names.prefix(o) for o in scene.objects]


def _check(scene: Scene, data: mujoco.MjData, target: _Target, info: EEInfo) -> ReachCheck:
    if info.model in names.ARM_MODELS:
        check = _check_arm
    elif info.model in names.BASE_MODELS:
        check = _check_mobile
    elif info.model == "conveyor":
        check = _check_conveyor
    else:
        check = _check_surface
    return check(scene, data, target, info)


def _check_arm(scene: Scene, data: mujoco.MjData, target: _Target, info: EEInfo) -> ReachCheck:
    ws, centre = target.ws, target.centre
    allowed = [(names.prefix(info.name), p) for p in _object_prefixes(scene)]
    best = None
    for axis in ((0.0, 0.0, -1.0), None):  # a top grasp first, then any orientation
        res = solve_ik(
            scene.model,
            data,
            info.hold_site,
            info.joints,
            centre,
            target_axis=axis,
            rot_tol=0.05,
            allowed_contacts=allowed,
            seed=0,
        )
        if res.success:
            return ReachCheck(ws, info.name, True, "", res.q)
        best = best or res
    assert best is not None
    if not best.in_limits:
        why = "no inverse-kinematics solution within the joint limits"
    elif not best.collision_free:
        why = f"the arm collides there ({', '.join(best.contacts[:3])})"
    else:
        why = f"no inverse-kinematics solution (closest {best.pos_error * 100:.1f} cm away)"
    return ReachCheck(ws, info.name, False, why, best.q)


def _check_mobile(scene: Scene, data: mujoco.MjData, target: _Target, info: EEInfo) -> ReachCheck:
    ws, centre, z_lo, z_hi = target.ws, target.centre, target.z_lo, target.z_hi
    model = scene.model
    site = data.site(info.hold_site)
    height = float(site.xpos[2])
    mismatch = _height_mismatch("tray", height, z_lo, z_hi)
    if mismatch:
        return ReachCheck(ws, info.name, False, mismatch)
    jx, jy, jyaw = (model.joint(j) for j in names.base_joints(info.name))
    probe = mujoco.MjData(model)
    probe.qpos[:] = data.qpos
    own = _subtree_mask(model, model.body(info.root_body).id)
    others = _movable_robot_mask(scene, info)
    # the tray site sits over the base origin: put the base under the centre, try headings
    offset = site.xpos[:2] - data.qpos[[jx.qposadr[0], jy.qposadr[0]]]
    reasons = []
    for yaw in np.linspace(0.0, math.pi, 4, endpoint=False):
        probe.qpos[jx.qposadr[0]] = centre[0] - offset[0]
        probe.qpos[jy.qposadr[0]] = centre[1] - offset[1]
        probe.qpos[jyaw.qposadr[0]] = yaw
        hits = _contacts(model, probe, own, ignore=others, objects=_object_prefixes(scene))
        if not hits:
            return ReachCheck(ws, info.name, True, "", probe.qpos.copy())
        reasons = hits
    return ReachCheck(ws, info.name, False, f"the robot collides there ({', '.join(reasons[:3])})")


def _check_surface(scene: Scene, data: mujoco.MjData, target: _Target, info: EEInfo) -> ReachCheck:
    ws, centre, z_lo, z_hi = target.ws, target.centre, target.z_lo, target.z_hi
    why = "no surface of it lies under the centre"
    for site_name in info.hold_sites:
        site = data.site(site_name)
        height = float(site.xpos[2])
        body = scene.model.site(site_name).bodyid
        mismatch = _height_mismatch("surface", height, z_lo, z_hi)
        if mismatch:
            why = mismatch
            continue
        if _over_body(scene.model, data, int(body[0]) if np.ndim(body) else int(body), centre):
            return ReachCheck(ws, info.name, True)
    return ReachCheck(ws, info.name, False, why)


def _check_conveyor(scene: Scene, data: mujoco.MjData, target: _Target, info: EEInfo) -> ReachCheck:
    ws, centre, z_lo, z_hi = target.ws, target.centre, target.z_lo, target.z_hi
    site = data.site(info.hold_site)
    height = float(site.xpos[2])
    mismatch = _height_mismatch("pallet", height, z_lo, z_hi)
    if mismatch:
        return ReachCheck(ws, info.name, False, mismatch)
    belt = data.body(info.root_body)
    rot = belt.xmat.reshape(3, 3)
    local = rot.T @ (centre - belt.xpos)
    travel = float(scene.model.joint(f"{names.prefix(info.name)}pallet_slide").range[1])
    if abs(local[0]) > travel + 1e-6:
        return ReachCheck(
            ws,
            info.name,
            False,
            f"{abs(local[0]):.2f} m along the belt, beyond the pallet's travel",
        )
    if not _over_body(scene.model, data, scene.model.body(info.root_body).id, centre):
        return ReachCheck(ws, info.name, False, "the centre is not over the belt")
    return ReachCheck(ws, info.name, True)


def _height_mismatch(what: str, height: float, z_lo: float, z_hi: float) -> str | None:
    if z_lo - Z_TOL <= height <= z_hi + Z_TOL:
        return None
    return f"its {what} is at {height:.2f} m, the workspace spans z {z_lo:.2f} to {z_hi:.2f} m"


def _over_body(model: mujoco.MjModel, data: mujoco.MjData, body: int, point: np.ndarray) -> bool:
    """Whether ``point`` lies, in x and y, within a collision geom of ``body`` (and its
    children), away from the edges by :data:`SURFACE_MARGIN`."""
    mask = _subtree_mask(model, body)
    for g in range(model.ngeom):
        if not mask[model.geom_bodyid[g]] or (
            model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0
        ):
            continue
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            continue
        rot = data.geom_xmat[g].reshape(3, 3)
        local = rot.T @ (point - data.geom_xpos[g])
        half = model.geom_size[g]
        if abs(local[0]) <= half[0] - SURFACE_MARGIN and abs(local[1]) <= half[1] - SURFACE_MARGIN:
            return True
    return False


def _subtree_mask(model: mujoco.MjModel, root: int) -> np.ndarray:
    mask = np.zeros(model.nbody, dtype=bool)
    mask[root] = True
    for b in range(root + 1, model.nbody):
        mask[b] = mask[model.body_parentid[b]]
    return mask


def _movable_robot_mask(scene: Scene, me: EEInfo) -> np.ndarray:
    """Bodies of the other robots that move about (mobile robots stand elsewhere later)."""
    model = scene.model
    mask = np.zeros(model.nbody, dtype=bool)
    for info in scene.end_effectors.values():
        if info.name != me.name and info.model in names.BASE_MODELS:
            mask |= _subtree_mask(model, model.body(info.root_body).id)
    return mask


def _contacts(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    own: np.ndarray,
    *,
    ignore: np.ndarray,
    objects: list[str],
) -> list[str]:
    mujoco.mj_forward(model, data)
    hits = []
    for i in range(data.ncon):
        c = data.contact[i]
        if c.dist >= -1e-3:
            continue
        b1, b2 = model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]
        if own[b1] == own[b2] or ignore[b1] or ignore[b2]:
            continue
        other = c.geom2 if own[b1] else c.geom1
        label = model.geom(other).name or model.body(model.geom_bodyid[other]).name
        if any(label.startswith(p) for p in objects):
            continue
        hits.append(label)
    return sorted(set(hits))
