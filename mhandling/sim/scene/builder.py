"""The scene builder: :func:`build_scene` turns a scenario into one MuJoCo :class:`Scene`
through ``mujoco.MjSpec``: end-effector models at their base poses ``[x, y, z, yaw]`` (metres,
degrees), workspace sites, objects at their initial configurations, one inactive grasp weld
per object and active end-effector. Names follow :mod:`mhandling.sim.scene.names`. See
docs/scenes.md#building-a-scene.
"""

from __future__ import annotations

import contextlib
import functools
import math
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from mhandling.errors import ScenarioError
from mhandling.io.resources import data_dir
from mhandling.io.scenario import EESpec, Scenario
from mhandling.sim.scene import names

#: penetration [m] beyond which two bodies count as inside each other at the start
OVERLAP_TOL = 2e-3
GRIPPER_OPEN = 0.048  #: finger travel of an open gripper [m]
PEDESTAL_RADIUS = 0.12  #: [m]


@dataclass(frozen=True)
class EEInfo:
    """Where one end-effector lives in the scene."""

    name: str
    kind: str
    model: str
    root_body: str
    hold_site: str
    hold_sites: tuple[str, ...]  #: one per piece of an end-effector in several pieces
    joints: tuple[str, ...]  #: joints that move it (arm and/or planar base)
    actuators: tuple[str, ...]
    active: bool


@dataclass(frozen=True)
class ObjectInfo:
    name: str
    model: str
    body: str
    joint: str
    welds: Mapping[str, str]  #: active end-effector -> weld equality name


@dataclass
class Scene:
    """A compiled scene with the map from scenario names to MJCF names."""

    scenario: Scenario
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    end_effectors: dict[str, EEInfo]
    objects: dict[str, ObjectInfo]
    home: np.ndarray  #: qpos of the ``home`` keyframe
    home_ctrl: np.ndarray
    warnings: list[str] = field(default_factory=list)

    def data_at_home(self) -> mujoco.MjData:
        """A fresh ``MjData`` at the ``home`` keyframe, forward kinematics done."""
        data = mujoco.MjData(self.model)
        data.qpos[:] = self.home
        data.ctrl[:] = self.home_ctrl
        for info in self.objects.values():
            for ee, weld in info.welds.items():
                data.eq_active[self.model.equality(weld).id] = int(
                    self._held_initially(info.name, ee)
                )
        mujoco.mj_forward(self.model, data)
        return data

    def _held_initially(self, obj: str, ee: str) -> bool:
        entry = next(o for o in self.scenario.objects if o.name == obj)
        return entry.initial.ee == ee

    def to_xml(self) -> str:
        return self.spec.to_xml()


def models_dir() -> Path:
    return data_dir("models")


def available_models() -> list[str]:
    root = models_dir()
    return sorted(p.name for p in root.iterdir() if (p / f"{p.name}.xml").is_file())


def available_objects() -> list[str]:
    return sorted(p.stem for p in (models_dir() / "objects").glob("*.xml") if p.name != "scene.xml")


def _ee_entry(scenario: Scenario, name: str) -> str:
    i = next(i for i, e in enumerate(scenario.end_effectors) if e.name == name)
    return f"end_effectors[{i}] ({name})"


def _obj_entry(scenario: Scenario, name: str) -> str:
    i = next(i for i, o in enumerate(scenario.objects) if o.name == name)
    return f"objects[{i}] ({name})"


def model_of(scenario: Scenario, ee: EESpec) -> str:
    """The model folder of an end-effector, checked to exist."""
    model = ee.model or names.DEFAULT_MODELS.get(ee.kind)
    known = available_models()
    if model is None or model not in known or model not in names.MODEL_FRAMES:
        usable = [m for m in known if m in names.MODEL_FRAMES]
        raise ScenarioError(
            scenario.source,
            f"{_ee_entry(scenario, ee.name)}.model",
            f"unknown model {model!r} (known: {', '.join(usable)})",
        )
    return model


def _load(path: Path) -> mujoco.MjSpec:
    return mujoco.MjSpec.from_file(str(path))


def _quat_from_euler_deg(rpy: Sequence[float]) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_euler2Quat(quat, np.radians(np.asarray(rpy, dtype=float)), "xyz")
    return quat


def _yaw_quat(yaw_deg: float) -> list[float]:
    half = math.radians(yaw_deg) / 2
    return [math.cos(half), 0.0, 0.0, math.sin(half)]


def _new_spec(name: str) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.timestep = 0.002
    spec.visual.headlight.diffuse = [0.6, 0.6, 0.6]
    spec.visual.headlight.ambient = [0.3, 0.3, 0.3]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    spec.visual.global_.offwidth = 1920
    spec.visual.global_.offheight = 1080
    spec.add_texture(
        name="groundplane",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        mark=mujoco.mjtMark.mjMARK_EDGE,
        rgb1=[0.2, 0.3, 0.4],
        rgb2=[0.1, 0.2, 0.3],
        markrgb=[0.8, 0.8, 0.8],
        width=300,
        height=300,
    )
    mat = spec.add_material(name="groundplane", texrepeat=[5, 5], texuniform=True, reflectance=0.2)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "groundplane"
    spec.add_material(name="pedestal", rgba=[0.3, 0.3, 0.32, 1.0])
    spec.worldbody.add_light(
        pos=[0, 0, 4], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    )
    spec.worldbody.add_light(pos=[2, -2, 3], dir=[-0.4, 0.4, -1], diffuse=[0.3, 0.3, 0.3])
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], material="groundplane"
    )
    return spec


@contextlib.contextmanager
def mujoco_warnings_as_errors(scenario: Scenario) -> Iterator[None]:
    """Turn a warning that MuJoCo prints while building into a :class:`ScenarioError`."""
    caught: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(caught.append)
    try:
        with warnings.catch_warnings(record=True) as python_warnings:
            warnings.simplefilter("always")
            yield
    finally:
        mujoco.set_mju_user_warning(previous)
    caught += [str(w.message) for w in python_warnings]  # MjSpec reports attach conflicts so
    if caught:
        raise ScenarioError(scenario.source, "scene", f"MuJoCo warns: {caught[0].splitlines()[0]}")


def build_scene(scenario: Scenario, *, check: bool = True) -> Scene:
    """Build, compile and (with ``check``) verify the scene of ``scenario``.

    Raises:
        ScenarioError: Naming the entries, for an unknown model, a scene that MuJoCo cannot
            compile or warns about, or (with ``check``) two bodies that start inside each
            other.
    """
    with mujoco_warnings_as_errors(scenario):
        return _build_scene(scenario, check)


def _build_scene(scenario: Scenario, check: bool) -> Scene:
    spec = _new_spec(scenario.name)
    ees: dict[str, EEInfo] = {}
    base_qpos: dict[str, float] = {}
    for ee in scenario.end_effectors:
        model = model_of(scenario, ee)
        ees[ee.name] = _attach_ee(spec, ee, model, base_qpos)
    for ws in scenario.workspaces:
        half = [0.5 * s for s in ws.box.size]
        spec.worldbody.add_site(
            name=names.workspace_site(ws.name),
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=list(ws.box.centre),
            size=half,
            group=5,
            rgba=[0.2, 0.8, 0.3, 0.25],
        )
    # stage 1: robots and furniture, to read holding frames at the home pose
    model1 = _compile(spec, scenario)
    data1 = mujoco.MjData(model1)
    home1, _ = _home_vectors(model1, ees, base_qpos, {})
    data1.qpos[:] = home1
    mujoco.mj_forward(model1, data1)
    pallets = _pallet_homes(scenario, model1, data1, ees)
    if pallets:  # under their home workspaces, before objects are put on them
        home1, _ = _home_vectors(model1, ees, base_qpos, {}, pallets)
        data1.qpos[:] = home1
        mujoco.mj_forward(model1, data1)

    objects: dict[str, ObjectInfo] = {}
    object_qpos: dict[str, np.ndarray] = {}
    counts: dict[str, int] = {}
    for entry in scenario.objects:
        otype = scenario.object_types[entry.type]
        model_name = otype.model or entry.type
        if model_name not in available_objects():
            raise ScenarioError(
                scenario.source,
                f"object_types.{entry.type}.model",
                f"unknown object model {model_name!r} (known: {', '.join(available_objects())})",
            )
        holder = ees[entry.initial.ee]
        pose = _initial_pose(scenario, entry.name, model_name, holder, entry, model1, data1, counts)
        objects[entry.name] = _attach_object(
            spec, scenario, entry.name, entry.type, model_name, ees
        )
        object_qpos[entry.name] = pose
    model = _compile(spec, scenario)
    home, ctrl = _home_vectors(
        model, ees, base_qpos, {o: (objects[o].joint, q) for o, q in object_qpos.items()}, pallets
    )
    for key in list(spec.keys):
        spec.delete(key)
    spec.add_key(name="home", qpos=home.tolist(), ctrl=ctrl.tolist())
    _add_camera(spec, scenario)
    model = _compile(spec, scenario)
    scene = Scene(scenario, spec, model, ees, objects, home, ctrl)
    if check:
        check_scene(scene)
    return scene


#: room [m] of the pallet drive's control range beyond the pallet's travel (the velocity lead
#: of the physics world's targets: kv / kp = 0.3 s at up to 1 m/s)
PALLET_LEAD = 0.3


def _stretch_conveyor(child: mujoco.MjSpec, length: float) -> None:
    """Make the conveyor model's belt ``length`` [m] long; its pallet travels to 0.2 m from
    either end."""
    belt = child.body("conveyor")
    half = float(child.geom("belt").size[0])
    factor = 0.5 * length / half
    for geom in belt.geoms:
        geom.pos = [geom.pos[0] * factor, geom.pos[1], geom.pos[2]]
        if geom.type == mujoco.mjtGeom.mjGEOM_BOX and geom.size[0] > 0.5 * half:
            geom.size = [geom.size[0] * factor, geom.size[1], geom.size[2]]
    travel = 0.5 * length - 0.2
    child.joint("pallet_slide").range = [-travel, travel]
    # the physics world's target leads the position by (kv / kp) times the velocity: the
    # control range leaves room for that lead at the ends of the travel
    child.actuator("pallet_drive").ctrlrange = [-travel - PALLET_LEAD, travel + PALLET_LEAD]


def _attach_ee(spec: mujoco.MjSpec, ee: EESpec, model: str, base_qpos: dict[str, float]) -> EEInfo:
    child = _load(models_dir() / model / f"{model}.xml")
    if model == "conveyor" and ee.length is not None:
        _stretch_conveyor(child, ee.length)
    root, _ = names.MODEL_FRAMES[model]
    x, y, z, yaw = ee.base or (0.0, 0.0, 0.0, 0.0)
    prefix = names.prefix(ee.name)
    joints: list[str] = []
    actuators: list[str] = []
    if model in names.BASE_MODELS:
        frame = spec.worldbody.add_frame(pos=[0, 0, 0])
        frame.attach_body(child.body(root), prefix, "")
        for jname, value in zip(names.base_joints(ee.name), (x, y, math.radians(yaw)), strict=True):
            base_qpos[jname] = value
        joints += names.base_joints(ee.name)
        actuators += [
            f"{prefix}actuator_base_x",
            f"{prefix}actuator_base_y",
            f"{prefix}actuator_base_yaw",
        ]
    elif ee.more_bases:  # furniture in several pieces: prefixes E/0/, E/1/, ...
        for k, (px, py, pz, pyaw) in enumerate(ee.bases):
            piece = _load(models_dir() / model / f"{model}.xml")
            frame = spec.worldbody.add_frame(pos=[px, py, pz], quat=_yaw_quat(pyaw))
            frame.attach_body(piece.body(root), f"{prefix}{k}{names.SEP}", "")
    else:
        frame = spec.worldbody.add_frame(pos=[x, y, z], quat=_yaw_quat(yaw))
        frame.attach_body(child.body(root), prefix, "")
        if z > 1e-6 and model in names.ARM_MODELS:
            spec.worldbody.add_geom(
                name=names.pedestal(ee.name),
                type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[PEDESTAL_RADIUS, z / 2, 0],
                pos=[x, y, z / 2],
                group=3,
            )
            spec.worldbody.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[PEDESTAL_RADIUS, z / 2, 0],
                pos=[x, y, z / 2],
                group=2,
                contype=0,
                conaffinity=0,
                material="pedestal",
            )
    if model == "conveyor":
        joints.append(f"{prefix}pallet_slide")
        actuators.append(f"{prefix}pallet_drive")
    if model in names.ARM_MODELS:
        gripper = _load(models_dir() / "gripper" / "gripper.xml")
        spec.site(f"{prefix}attachment_site").attach_body(
            gripper.body("gripper_base"), names.gripper_prefix(ee.name), ""
        )
        joints += names.arm_joints(ee.name)
        actuators += names.arm_actuators(ee.name)
    if ee.more_bases:
        hold_sites = tuple(
            names.hold_site(f"{ee.name}{names.SEP}{k}", model) for k in range(len(ee.bases))
        )
        root_name = names.root_body(f"{ee.name}{names.SEP}0", model)
    else:
        hold_sites = (names.hold_site(ee.name, model),)
        root_name = names.root_body(ee.name, model)
    return EEInfo(
        ee.name,
        ee.kind,
        model,
        root_name,
        hold_sites[0],
        hold_sites,
        tuple(joints),
        tuple(actuators),
        ee.active and model in names.ARM_MODELS,
    )


def _attach_object(
    spec: mujoco.MjSpec,
    scenario: Scenario,
    obj: str,
    otype: str,
    model_name: str,
    ees: Mapping[str, EEInfo],
) -> ObjectInfo:
    child = _load(models_dir() / "objects" / f"{model_name}.xml")
    frame = spec.worldbody.add_frame()
    frame.attach_body(child.body(model_name), names.prefix(obj), "")
    body = names.object_body(obj, model_name)
    anchor = list(spec.site(f"{obj}/grasp_centre").pos)
    welds: dict[str, str] = {}
    for ee in scenario.end_effectors:
        info = ees[ee.name]
        if not info.active or otype not in ee.grasps:
            continue
        weld = names.grasp_weld(obj, ee.name)
        eq = spec.add_equality(
            name=weld,
            type=mujoco.mjtEq.mjEQ_WELD,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            name1=f"{names.gripper_prefix(ee.name)}gripper_base",
            name2=body,
            active=False,
            solref=[0.005, 1.0],
        )
        eq.data[0:3] = anchor
        welds[ee.name] = weld
    return ObjectInfo(obj, model_name, body, names.object_joint(obj, model_name), welds)


def _object_bottom(model_name: str, quat: np.ndarray) -> float:
    """Lowest z [m] of the object's collision geometry when its body frame is turned by
    ``quat`` (body origin at 0)."""
    spec = _load(models_dir() / "objects" / f"{model_name}.xml")
    body = spec.body(model_name)
    body.quat = quat
    for j in list(body.joints):
        spec.delete(j)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    lowest = math.inf
    for g in range(model.ngeom):
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        rot = data.geom_xmat[g].reshape(3, 3)
        for corner in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3):
            p = data.geom_xpos[g] + rot @ (centre + corner * half)
            lowest = min(lowest, float(p[2]))
    return 0.0 if lowest == math.inf else lowest


def _initial_pose(
    scenario: Scenario,
    obj: str,
    model_name: str,
    holder: EEInfo,
    entry: object,
    model: mujoco.MjModel,
    data: mujoco.MjData,
    counts: dict[str, int],
) -> np.ndarray:
    """Free-joint qpos (x, y, z, quaternion) of an object at its initial configuration."""
    from mhandling.io.scenario import ObjectEntry

    assert isinstance(entry, ObjectEntry)
    otype = scenario.object_types[entry.type]
    ws = scenario.workspace(entry.initial.workspace)
    if entry.initial.position is not None:
        x, y = entry.initial.position[0], entry.initial.position[1]
    else:
        k = counts.get(ws.name, 0)
        counts[ws.name] = k + 1
        cx, cy, _ = ws.box.centre
        x, y = cx, cy + 0.14 * ((k + 1) // 2) * (1 if k % 2 else -1)
    # the piece of the holder nearest to the object
    site = min(
        (data.site(s) for s in holder.hold_sites),
        key=lambda st: float(np.hypot(st.xpos[0] - x, st.xpos[1] - y)),
    )
    hold_pos = site.xpos.copy()
    if holder.active:  # held in a hand: its grasp centre at the tool centre point
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, site.xmat)
        grasp = _load(models_dir() / "objects" / f"{model_name}.xml").site("grasp_centre").pos
        rot = site.xmat.reshape(3, 3)
        return np.concatenate([hold_pos - rot @ np.asarray(grasp), quat])
    rpy = otype.orientations.get(entry.initial.grasp, (0.0, 0.0, 0.0))
    quat = _quat_from_euler_deg(rpy)
    z = float(hold_pos[2]) - _object_bottom(model_name, quat) + 1e-4
    return np.array([x, y, z, *quat])


def _pallet_homes(
    scenario: Scenario, model: mujoco.MjModel, data: mujoco.MjData, ees: Mapping[str, EEInfo]
) -> dict[str, float]:
    """Per conveyor with a home workspace, the position [m] of its pallet's slide that puts
    the pallet under the workspace's centre (within its travel), in ``data`` (kinematics
    done): where a plan has it at the start."""
    out: dict[str, float] = {}
    for ee in scenario.end_effectors:
        info = ees[ee.name]
        if info.model != "conveyor" or ee.home is None:
            continue
        joint = model.joint(f"{names.prefix(ee.name)}pallet_slide")
        axis = data.xmat[int(joint.bodyid[0])].reshape(3, 3) @ np.asarray(joint.axis)
        centre = np.asarray(scenario.workspace(ee.home).box.centre)
        offset = centre - data.site(info.hold_site).xpos
        q = float(data.qpos[int(joint.qposadr[0])]) + float(offset @ axis)
        lo, hi = (float(v) for v in joint.range)
        out[ee.name] = min(max(q, lo), hi)
    return out


def _home_vectors(
    model: mujoco.MjModel,
    ees: Mapping[str, EEInfo],
    base_qpos: Mapping[str, float],
    objects: Mapping[str, tuple[str, np.ndarray]],
    pallets: Mapping[str, float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """qpos and ctrl of the scene's home: arms at their model's home posture, grippers open,
    mobile robots at their base poses, conveyors' pallets at ``pallets`` (by end-effector,
    [m] along the belt; default: the model's), objects at their initial poses."""
    qpos = model.qpos0.copy()
    ctrl = np.zeros(model.nu)
    arm_home = _arm_home()
    for info in ees.values():
        if info.model in names.ARM_MODELS:
            for jname, q in zip(names.arm_joints(info.name), arm_home, strict=True):
                qpos[model.jnt_qposadr[model.joint(jname).id]] = q
            for aname, q in zip(names.arm_actuators(info.name), arm_home, strict=True):
                ctrl[model.actuator(aname).id] = q
            grip = f"{names.gripper_prefix(info.name)}"
            for finger in ("left_finger_joint", "right_finger_joint"):
                qpos[model.jnt_qposadr[model.joint(grip + finger).id]] = GRIPPER_OPEN
            ctrl[model.actuator(grip + "gripper").id] = GRIPPER_OPEN
    for jname, value in base_qpos.items():
        qpos[model.jnt_qposadr[model.joint(jname).id]] = value
        act = jname.replace("/base_", "/actuator_base_")
        ctrl[model.actuator(act).id] = value
    for ee, q in (pallets or {}).items():
        prefix = names.prefix(ee)
        qpos[model.jnt_qposadr[model.joint(f"{prefix}pallet_slide").id]] = q
        ctrl[model.actuator(f"{prefix}pallet_drive").id] = q
    for joint, q in objects.values():
        adr = model.jnt_qposadr[model.joint(joint).id]
        qpos[adr : adr + 7] = q
    return qpos, ctrl


@functools.cache
def _arm_home() -> np.ndarray:
    """The ``home`` posture of the arm model [rad]."""
    arm = mujoco.MjModel.from_xml_path(str(models_dir() / "kuka_lwr4" / "kuka_lwr4.xml"))
    return np.asarray(arm.key("home").qpos[:7]).copy()


def _add_camera(spec: mujoco.MjSpec, scenario: Scenario, fovy: float = 40.0) -> None:
    """A camera ``overview`` in front of the factory (from -y, above) that frames all of it."""
    pts = [b[:3] for e in scenario.end_effectors for b in e.bases]
    pts += [(b[0], b[1], b[2] + 1.3) for e in scenario.end_effectors for b in e.bases]
    pts += [w.box.centre for w in scenario.workspaces]
    for e in scenario.end_effectors:
        for box in e.reach:
            pts += [(box.lo[0], box.lo[1], 0.0), (box.hi[0], box.hi[1], box.hi[2])]
    lo = np.min(np.asarray(pts, dtype=float), axis=0) - 0.4
    hi = np.max(np.asarray(pts, dtype=float), axis=0) + 0.4
    centre = 0.5 * (lo + hi)
    centre[2] = 0.45
    direction = np.array([0.25, -1.0, 1.0])
    direction /= np.linalg.norm(direction)
    # far enough for the width along x (4:3 picture) and for the depth and height
    fovx = 2 * math.atan(math.tan(math.radians(fovy) / 2) * 4 / 3)
    half_x = 0.5 * max(hi[0] - lo[0], 2.0)
    half_yz = 0.5 * max(hi[1] - lo[1], hi[2] - lo[2], 1.5)
    distance = max(half_x / math.tan(fovx / 2), half_yz / math.tan(math.radians(fovy) / 2)) * 1.05
    pos = centre + direction * distance
    forward = -direction
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    spec.worldbody.add_camera(
        name=names.OVERVIEW_CAMERA,
        pos=pos.tolist(),
        xyaxes=[*right.tolist(), *up.tolist()],
        fovy=fovy,
    )


def _compile(spec: mujoco.MjSpec, scenario: Scenario) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        raise ScenarioError(
            scenario.source, "scene", f"MuJoCo cannot compile the scene: {exc}"
        ) from None


# --------------------------------------------------------------------------- checks


def entity_of(name: str) -> str:
    """The scenario entity an MJCF name belongs to (its first path component)."""
    return name.split(names.SEP, 1)[0] if names.SEP in name else name


def geom_entity(model: mujoco.MjModel, geom: int) -> str:
    name = model.geom(geom).name
    if name:
        return entity_of(name)
    body = model.body(model.geom_bodyid[geom]).name
    return entity_of(body) if body else "world"


def check_scene(scene: Scene, *, seconds: float = 0.0) -> None:
    """Refuse a scene whose bodies start inside each other or that MuJoCo warns about."""
    model = scene.model
    data = scene.data_at_home()
    problems = []
    for i in range(data.ncon):
        c = data.contact[i]
        if c.dist >= -OVERLAP_TOL:
            continue
        a, b = geom_entity(model, c.geom1), geom_entity(model, c.geom2)
        if a == b:
            continue
        problems.append((c.dist, a, b, model.geom(c.geom1).name, model.geom(c.geom2).name))
    if problems:
        problems.sort()
        dist, a, b, ga, gb = problems[0]
        raise ScenarioError(
            scene.scenario.source,
            f"{_entry_of(scene.scenario, a)} and {_entry_of(scene.scenario, b)}",
            f"start inside each other ({ga or 'geom'} and {gb or 'geom'} overlap by "
            f"{-dist * 1000:.0f} mm)",
        )
    steps = round(seconds / model.opt.timestep)
    for _ in range(steps):
        mujoco.mj_step(model, data)
    raise_on_warnings(scene, data)


def raise_on_warnings(scene: Scene, data: mujoco.MjData) -> None:
    for wname, w in mujoco.mjtWarning.__members__.items():
        if wname == "mjNWARNING":
            continue
        info = data.warning[int(w)]
        if info.number > 0:
            raise ScenarioError(
                scene.scenario.source,
                "scene",
                f"MuJoCo warns {wname} ({info.number} times, last info {info.lastinfo})",
            )


def _entry_of(scenario: Scenario, entity: str) -> str:
    if any(e.name == entity for e in scenario.end_effectors):
        return _ee_entry(scenario, entity)
    if any(o.name == entity for o in scenario.objects):
        return _obj_entry(scenario, entity)
    return entity
