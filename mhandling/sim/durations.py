"""Arc durations from motions: what the executor's timed motions take, computed once per arc
in the scene and cached.

:func:`compute_durations` converts every arc of every object (through the kinematic checker,
whose cache the planner then reuses) and times the motions that realise it, with the
executor's planners (:func:`~mhandling.sim.motion.arm.plan_arm`,
:func:`~mhandling.sim.motion.base.plan_base`, seeded) and timing
(:func:`~mhandling.sim.motion.timing.time_optimal`):

- a grasp transition: the scenario's handling times of the two end-effectors, plus the time
  of the giver's retreat when the giver is an arm (the executor runs it after the release);
  for a hand-over between two arms, plus what the taker's approach around the giver holding
  the object takes beyond its free approach (from where it typically lets go of an object,
  the same start for both; travel, below, is timed without the giver there);
- a displacement: the loaded motion from the end-effector's configuration where it took the
  object (its configuration in a transition into the source state) to its configuration where
  it hands it on (in a transition out of the target state; the displacement's own target
  configuration when there is none), since the executor moves straight to the transfer;
  an arm carries the object in its gripper at its grasp there (its pose in that transition,
  first from the object's initial state), checked against everything as the executor checks
  it (:class:`~mhandling.sim.motion.validity.ArmValidity` with ``held_object``), with the
  mobile robots and conveyors' pallets of both transitions standing where they give or take
  it;
- the empty travel of a movable end-effector from workspace ``a`` to ``b``: from where it is
  after letting an object go in ``a`` (an arm: the end of its retreat) to its configuration
  taking one in ``b``; for an arm also from ``a`` to itself (the plan's nominal travel counts
  0 there, the arm moves all the same). These configurations differ by object and grasp,
  and travel has one duration per pair of workspaces: of all the pairs, the one whose
  straight motion takes the median time is planned; an arm plans it with the object it goes
  to take at its pose there, no obstacle to the gripper, one to the links (``take_object``),
  and the mobile robot or pallet that gives it standing there.

Arm motions are timed with the executor's validity test of the timed motion
(``time_optimal(path, valid=validity.segment_valid)``).

An arc whose conversion fails keeps its nominal duration (the checker rejects it anyway); a
motion that cannot be planned from the home keyframe is timed on the straight joint path.

:func:`motion_domain` applies them, read from the cache when the scene's fingerprint
(:func:`fingerprint`: the compiled scene's MJCF, the nominal domain and the motion limits) is
stored there (:mod:`mhandling.io.database`, tables ``motion_sets`` and ``motion_durations``;
the cache file :func:`~mhandling.io.database.cache_file` for scenario files; the bundled
scenarios' durations also ship precomputed, :func:`bundled_cache`). Times in seconds.
"""

from __future__ import annotations

import hashlib
import json
import math
import sqlite3
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from mhandling.io import database
from mhandling.io.resources import data_dir
from mhandling.io.scenario import Scenario
from mhandling.planning.domain import Arc, ArcKind, Domain, ObjectSpec, State
from mhandling.plans.plan import Step
from mhandling.sim.grasp.checker import KinematicChecker, make_checker
from mhandling.sim.grasp.conversion import StepConversion
from mhandling.sim.grasp.poses import Pose
from mhandling.sim.motion import paths, timing
from mhandling.sim.motion.arm import RUN_SIMPLIFY, RUN_TRIES, plan_arm
from mhandling.sim.motion.base import plan_base
from mhandling.sim.motion.errors import MotionError
from mhandling.sim.motion.paths import JointPath
from mhandling.sim.motion.validity import ArmValidity
from mhandling.sim.render import default_data
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import Scene

#: an end-effector's joints and their values
_Config = tuple[tuple[str, ...], np.ndarray]
#: a configuration taking an object: the configuration, the object, its pose there (None: not
#: known) and where the mobile robots of the transfer stand
_Taking = tuple[_Config, str | None, Pose | None, tuple[_Config, ...]]

#: the file of :func:`bundled_cache`
BUNDLED_CACHE = "motion_durations.db"

#: starts (the taker's release configurations) of the approach timed for a hand-over between
#: two arms, at most
HANDOVER_STARTS = 5

#: version of the rules above; part of the fingerprint, so that a change recomputes
METHOD = 7


@dataclass
class MotionTimer:
    """Times the motions of one scene from its home keyframe, each distinct one once.

    Attributes:
        scene: The scene.
        seed: Seed of the motion planners (the executor's default is 0).
        plannings: Motion plannings made (calls of ``plan_arm`` and ``plan_base``).
    """

    scene: Scene
    seed: int = 0
    plannings: int = 0
    _memo: dict[tuple[object, ...], float] = field(default_factory=dict, repr=False)
    _data: mujoco.MjData | None = field(default=None, repr=False)

    @property
    def data(self) -> mujoco.MjData:
        if self._data is None:
            self._data = default_data(self.scene.model)
        return self._data

    def motion(
        self,
        ee: str,
        joints: Sequence[str],
        q0: Sequence[float] | np.ndarray,
        q1: Sequence[float] | np.ndarray,
        obj: str | None = None,
        *,
        pose: Pose | None = None,
        loaded: bool = False,
        stand: Sequence[_Config] = (),
    ) -> float:
        """Duration [s] of ``ee``'s motion from ``q0`` to ``q1`` (values of ``joints``),
        planned and timed as the executor plans and times it.

        ``obj`` is the object it carries (``loaded``) or goes to take, at ``pose`` (None: where
        the home keyframe has it): for an arm, a carried object is held in the gripper at its
        pose there with the arm at ``q0`` (its grasp) and moves with it, an object to take is
        no obstacle to the gripper, one to the links; for a mobile robot, it is no obstacle.
        An arm plans with the end-effectors of ``stand`` at their configurations (the mobile
        robot it hands the object to or takes it from, waiting there).
        """
        start, goal = np.array(q0, dtype=float), np.array(q1, dtype=float)
        joints = tuple(joints)
        mobile = set(joints) == set(names.base_joints(ee))
        if mobile:
            i = joints.index(names.base_joints(ee)[2])
            goal[i] = start[i] + math.remainder(goal[i] - start[i], 2 * math.pi)
        if float(np.max(np.abs(goal - start))) < 1e-4:
            return 0.0
        where = None if pose is None else (*np.round(pose.pos, 4), *np.round(pose.quaternion, 4))
        beside = tuple((j, tuple(np.round(q, 4))) for j, q in stand)
        key: tuple[object, ...] = (ee, joints, tuple(np.round(start, 4)), tuple(np.round(goal, 4)))
        key += (obj, where, loaded, beside)
        if key in self._memo:
            return self._memo[key]
        info = self.scene.end_effectors[ee]
        path = JointPath(joints, np.vstack([start, goal]))
        valid: Callable[[np.ndarray, np.ndarray], bool] | None = None
        try:
            if info.active:
                view = self._view(obj, pose, [*stand, *([(joints, start)] if loaded else [])])
                validity = ArmValidity(
                    self.scene,
                    view,
                    ee,
                    held_object=obj if loaded else None,
                    take_object=None if loaded else obj,
                )
                self.plannings += 1
                found = plan_arm(
                    self.scene,
                    view,
                    ee,
                    goal,
                    q_start=start,
                    validity=validity,
                    seed=self.seed,
                    simplify=RUN_SIMPLIFY,
                    tries=RUN_TRIES,
                )
                path = JointPath(joints, found.waypoints)
                valid = validity.segment_valid
            elif mobile:
                self.plannings += 1
                path = self._base_path(ee, joints, start, goal, obj)
        except MotionError:
            valid = None  # timed on the straight path
        out = float(timing.time_optimal(path, valid=valid).duration)
        self._memo[key] = out
        return out

    def _view(
        self, obj: str | None, pose: Pose | None, configs: Sequence[_Config] = ()
    ) -> mujoco.MjData:
        """The home keyframe with ``obj`` at ``pose`` (where it is when either is None) and
        the joints of ``configs`` at their values (kinematics done)."""
        moved = obj is not None and pose is not None
        if not moved and not configs:
            return self.data
        m = self.scene.model
        view = mujoco.MjData(m)
        view.qpos[:] = self.data.qpos
        for joints, q in configs:
            for j, v in zip(joints, q, strict=True):
                view.qpos[m.jnt_qposadr[m.joint(j).id]] = v
        if obj is not None and pose is not None:
            a = int(m.jnt_qposadr[m.joint(self.scene.objects[obj].joint).id])
            view.qpos[a : a + 3] = pose.pos
            view.qpos[a + 3 : a + 7] = pose.quaternion
        mujoco.mj_kinematics(m, view)
        return view

    def _base_path(
        self, ee: str, joints: tuple[str, ...], start: np.ndarray, goal: np.ndarray, obj: str | None
    ) -> JointPath:
        order = [joints.index(j) for j in names.base_joints(ee)]
        view = mujoco.MjData(self.scene.model)
        view.qpos[:] = self.data.qpos
        m = self.scene.model
        for j, v in zip(names.base_joints(ee), start[order], strict=True):
            view.qpos[m.jnt_qposadr[m.joint(j).id]] = v
        mujoco.mj_kinematics(m, view)
        others = [e for e, i in self.scene.end_effectors.items() if i.kind == "mobile" and e != ee]
        found = plan_base(
            self.scene,
            view,
            ee,
            goal[order],
            seed=self.seed,
            exclude=(*others, *(() if obj is None else (obj,))),
        )
        back = [found.joints.index(j) for j in joints]
        return JointPath(joints, found.waypoints[:, back])

    def retreat(self, conv: StepConversion, ee: str) -> float:
        """Duration [s] of ``ee``'s retreat in ``conv`` (0 when it has none)."""
        planned = [r for r in conv.retreat if r.ee == ee]
        if not planned or any(r.joints != planned[0].joints for r in planned):
            return 0.0
        cfg = conv.config(ee)
        if tuple(cfg.joints) != tuple(planned[0].joints):
            return 0.0
        q = np.vstack([np.asarray(cfg.q), *[np.asarray(r.q) for r in planned]])
        return float(timing.time_optimal(JointPath(tuple(cfg.joints), q)).duration)


@dataclass(frozen=True)
class MotionDurations:
    """The motion durations of a domain [s].

    Attributes:
        arcs: By ``(object, source, target)``.
        travel: By ``(end-effector, from workspace, to workspace)``.
        fingerprint: Of the scene and domain they were computed for.
        plannings: Motion plannings their computation made (0: read from the cache).
        seconds: Wall time of their computation [s].
        cached: Whether they were read from the cache.
        infeasible: The arcs whose conversion failed: the kinematic checker rejects them.
    """

    arcs: dict[tuple[str, State, State], float]
    travel: dict[tuple[str, str, str], float]
    fingerprint: str
    plannings: int = 0
    seconds: float = 0.0
    cached: bool = False
    infeasible: frozenset[tuple[str, State, State]] = frozenset()

    def apply(self, domain: Domain, *, feasible: bool = False) -> Domain:
        """``domain`` with these durations, its arms drawing back as the executor's do
        (:attr:`~mhandling.planning.domain.EndEffector.draws_back`: an arm travels to an
        object another arm put down in its workspace once that one has drawn back); with
        ``feasible``, without the arcs the robots cannot realise (what a planner without the
        kinematic check needs, such as the expert in abstract mode)."""
        timed = domain.with_durations(self.arcs, self.travel, self.infeasible if feasible else ())
        return timed.drawing_back("arm")


def _listed(config: _Config | None) -> list[_Config]:
    return [] if config is None else [config]


def _typical(starts: list[_Config], goals: list[_Taking]) -> tuple[_Config, _Taking] | None:
    """Of the (start, goal) pairs of the same joints, the one whose straight motion takes the
    median time (the configurations differ by object and grasp; travel is one duration per
    end-effector and pair of workspaces)."""
    pairs = [(a, b) for a in starts for b in goals if a[0] == b[0][0]]
    if not pairs:
        return None

    def straight(pair: tuple[_Config, _Taking]) -> float:
        (joints, q0), ((_, q1), _, _, _) = pair
        return paths.time_parameterize(JointPath(joints, np.vstack([q0, q1]))).duration

    pairs.sort(key=straight)
    return pairs[len(pairs) // 2]


def fingerprint(scene: Scene, domain: Domain, seed: int = 0) -> str:
    """A hash of what the durations depend on: the compiled scene (its MJCF), the nominal
    domain (arcs, handling times), the motion limits, the planners' seed and :data:`METHOD`."""
    h = hashlib.sha256()
    h.update(scene.spec.to_xml().encode())
    h.update(json.dumps(domain.to_json(), sort_keys=True).encode())
    limits = (paths.ARM_VMAX, paths.ARM_AMAX, paths.BASE_VMAX, paths.BASE_AMAX)
    h.update(json.dumps([limits, timing.DEVIATION, seed, METHOD]).encode())
    return h.hexdigest()


def compute_durations(
    scene: Scene,
    domain: Domain,
    *,
    checker: KinematicChecker | None = None,
    seed: int = 0,
) -> MotionDurations:
    """The motion durations of every arc and travel of ``domain`` (see the module docstring).

    Args:
        scene: The scene of the domain's scenario.
        domain: The nominal domain (its transition durations are the handling times).
        checker: The kinematic checker whose conversions to use (and fill); a new one when
            None.
        seed: Seed of the motion planners.
    """
    t0 = time.perf_counter()
    checker = checker if checker is not None else make_checker(scene)
    timer = MotionTimer(scene, seed)
    convs: dict[tuple[str, State, State], StepConversion] = {}
    infeasible: set[tuple[str, State, State]] = set()

    def conv(o: ObjectSpec, a: Arc) -> StepConversion | None:
        key = (o.name, a.source, a.target)
        if key not in convs:
            name = checker.object_name(o)
            convs[key] = checker.convert(name, Step(a.source, a.target, 0.0, a.duration))
        c = convs[key]
        if not c.ok:
            infeasible.add(key)
        return c if c.ok else None

    def q_of(c: StepConversion | None, ee: str) -> _Config | None:
        if c is None:
            return None
        try:
            cfg = c.config(ee)
        except KeyError:
            return None
        return tuple(cfg.joints), np.asarray(cfg.q, dtype=float)

    def mobiles(c: StepConversion, ee: str) -> tuple[_Config, ...]:
        """Where the mobile robots and conveyors' pallets of ``c`` other than ``ee`` stand in
        it."""
        return tuple(
            (tuple(x.joints), np.asarray(x.q, dtype=float))
            for x in c.configs
            if x.ee != ee
            and (
                scene.end_effectors[x.ee].kind == "mobile"
                or scene.end_effectors[x.ee].model == "conveyor"
            )
        )

    arcs: dict[tuple[str, State, State], float] = {}
    release: dict[tuple[str, str], list[_Config]] = {}  # where givers are after letting go
    take: dict[tuple[str, str], list[_Taking]] = {}  # where takers take what
    anywhere: dict[tuple[str, str], _Config] = {}  # any configuration there, first found
    # arm-to-arm hand-overs: (object, arc, the taker there, the object's pose, mobile robots)
    handovers: list[tuple[str, Arc, _Config, Pose | None, tuple[_Config, ...]]] = []
    held: dict[tuple[str, State, State], _Config] = {}  # the giver of each, holding it there
    for o in domain.objects:
        into: dict[State, list[Arc]] = {}
        out_of: dict[State, list[Arc]] = {}
        for a in o.arcs:
            if a.kind == ArcKind.TRANSITION:
                into.setdefault(a.target, []).append(a)
                out_of.setdefault(a.source, []).append(a)
        for a in o.arcs:
            c = conv(o, a)
            if c is None or a.kind != ArcKind.TRANSITION:
                continue
            giver, taker, ws = a.source.ee, a.target.ee, a.source.workspace
            arcs[(o.name, a.source, a.target)] = a.duration + timer.retreat(c, giver)
            given, taken = q_of(c, giver), q_of(c, taker)
            if given is not None:
                after = [r for r in c.retreat if r.ee == giver]
                end = (tuple(after[-1].joints), np.asarray(after[-1].q)) if after else given
                release.setdefault((giver, ws), []).append(end)
                anywhere.setdefault((giver, ws), given)
            if taken is not None:
                take.setdefault((taker, ws), []).append(
                    (taken, o.name, c.object_pose, mobiles(c, taker))
                )
                anywhere.setdefault((taker, ws), taken)
                arms = scene.end_effectors[giver].active and scene.end_effectors[taker].active
                if given is not None and arms:
                    handovers.append((o.name, a, taken, c.object_pose, mobiles(c, taker)))
                    held[(o.name, a.source, a.target)] = given
        for a in o.arcs:
            c = conv(o, a)
            if c is None or a.kind == ArcKind.TRANSITION:
                continue
            ee = a.source.ee
            # where it hands the object on, and the mobile robot waiting for it there
            goal, stand = next(
                (
                    (q, mobiles(b_conv, ee))
                    for b in out_of.get(a.target, [])
                    if (b_conv := conv(o, b)) is not None and (q := q_of(b_conv, ee)) is not None
                ),
                (q_of(c, ee), ()),
            )
            # where it took the object, the object's pose there (its grasp) and the mobile
            # robot that gave it, still there; first from the object's initial state (a state
            # the plan may never use can hold it elsewhere)
            takers = sorted(into.get(a.source, []), key=lambda b: b.source != o.initial)
            taking: list[tuple[_Config | None, Pose | None, tuple[_Config, ...]]] = [
                (q_of(b_conv, ee), b_conv.object_pose, mobiles(b_conv, ee))
                for b in takers
                if (b_conv := conv(o, b)) is not None
            ]
            begin, grasp, gave = next(
                ((q, pose, by) for q, pose, by in taking if q is not None),
                (anywhere.get((ee, a.source.workspace)), None, ()),
            )
            if begin is None or goal is None or begin[0] != goal[0]:
                continue
            # a mobile robot at both ends stands where it takes the object
            stand = tuple({q[0]: q for q in (*gave, *stand)}.values())
            arcs[(o.name, a.source, a.target)] = timer.motion(
                ee, begin[0], begin[1], goal[1], o.name, pose=grasp, loaded=True, stand=stand
            )
    travel: dict[tuple[str, str, str], float] = {}
    for e in domain.end_effectors:
        if not e.movable:
            continue
        pairs = list(e.travel)
        if scene.end_effectors[e.name].active:
            pairs += sorted({(w, w) for (ee, w) in take if ee == e.name})
        for wa, wb in pairs:
            starts = release.get((e.name, wa)) or _listed(anywhere.get((e.name, wa)))
            goals = take.get((e.name, wb)) or [
                (q, None, None, ()) for q in _listed(anywhere.get((e.name, wb)))
            ]
            pair = _typical(starts, goals)
            if pair is not None:
                begin, (goal, obj, pose, stand) = pair
                if not scene.end_effectors[e.name].active:
                    # a mobile robot's travel: every object an obstacle
                    obj, pose, stand = None, None, ()
                travel[(e.name, wa, wb)] = timer.motion(
                    e.name, begin[0], begin[1], goal[1], obj, pose=pose, stand=stand
                )
    # the taker of an arm-to-arm hand-over approaches around the giver holding the object,
    # from where it let go of its previous object: what that takes beyond the travel the plan
    # charges it into that workspace (timed without the giver there) is the hand-over's
    for name, a, taken, pose, stand in handovers:
        taker, ws = a.target.ee, a.target.workspace
        starting: dict[tuple[float, ...], _Config] = {
            tuple(np.round(q, 4)): (joints, q)
            for (e, _), qs in sorted(release.items())
            if e == taker
            for joints, q in qs
            if joints == taken[0]
        }
        charged = sorted(d for (e, _, b), d in travel.items() if e == taker and b == ws)
        if not starting or not charged:
            continue
        key = (name, a.source, a.target)
        around = sorted(
            timer.motion(taker, q[0], q[1], taken[1], name, pose=pose, stand=(*stand, held[key]))
            for q in list(starting.values())[:HANDOVER_STARTS]
        )
        extra = around[len(around) // 2] - charged[len(charged) // 2]
        arcs[key] += max(0.0, extra)
    return MotionDurations(
        arcs,
        travel,
        fingerprint(scene, domain, seed),
        timer.plannings,
        time.perf_counter() - t0,
        infeasible=frozenset(infeasible),
    )


def motion_durations(
    scene: Scene,
    domain: Domain,
    *,
    checker: KinematicChecker | None = None,
    seed: int = 0,
    cache: Path | str | None = None,
) -> MotionDurations:
    """:func:`compute_durations` once per scene: read from the cache file when its
    fingerprint is stored there, else computed and stored.

    Args:
        scene, domain, checker, seed: As for :func:`compute_durations`.
        cache: The SQLite file of the cache; when None,
            :func:`~mhandling.io.database.cache_file`, and then :func:`bundled_cache` (read
            only).
    """
    key = fingerprint(scene, domain, seed)
    path = Path(cache) if cache is not None else database.cache_file()
    by_name = {(o.name, str(a.source), str(a.target)): a for o in domain.objects for a in o.arcs}
    stored = _read(path, key)
    if stored is None and cache is None:
        stored = _read(bundled_cache(), key)
    if stored is not None:
        arcs = {}
        for (obj, s, t), d in stored.arcs.items():
            a = by_name.get((obj, s, t))
            if a is not None:
                arcs[(obj, a.source, a.target)] = d
        infeasible = frozenset(
            (k[0], a.source, a.target) for k in stored.infeasible if (a := by_name.get(k))
        )
        return MotionDurations(
            arcs, stored.travel, key, 0, stored.seconds, cached=True, infeasible=infeasible
        )
    out = compute_durations(scene, domain, checker=checker, seed=seed)
    rows = database.StoredDurations(
        {(o, str(s), str(t)): d for (o, s, t), d in out.arcs.items()},
        dict(out.travel),
        out.plannings,
        out.seconds,
        frozenset((o, str(s), str(t)) for o, s, t in out.infeasible),
    )
    _write(path, key, domain.scenario, rows)
    return out


def motion_domain(
    scene: Scene,
    domain: Domain,
    *,
    checker: KinematicChecker | None = None,
    seed: int = 0,
    cache: Path | str | None = None,
    feasible: bool = False,
) -> Domain:
    """``domain`` with its motion durations (:func:`motion_durations`; ``feasible``: see
    :meth:`MotionDurations.apply`)."""
    durations = motion_durations(scene, domain, checker=checker, seed=seed, cache=cache)
    return durations.apply(domain, feasible=feasible)


def scenario_motion_domain(
    scenario: Scenario, domain: Domain | None = None, *, feasible: bool = False
) -> Domain:
    """The domain of ``scenario`` (or ``domain``, its nominal domain) with its motion
    durations, its scene built here (:func:`motion_domain`)."""
    from mhandling.io.inputs import domain_of
    from mhandling.sim.scene.builder import build_scene

    nominal = domain if domain is not None else domain_of(scenario)
    return motion_domain(build_scene(scenario), nominal, feasible=feasible)


def bundled_cache() -> Path:
    """The durations of the bundled scenarios, computed ahead and shipped beside them
    (``envs/`` :data:`BUNDLED_CACHE`; remade by ``scripts/bundled_durations.py``): read when
    the user's cache lacks a scene, never written at run time."""
    return data_dir("envs") / BUNDLED_CACHE


def _read(path: Path, key: str) -> database.StoredDurations | None:
    if not path.exists():
        return None
    try:
        con = sqlite3.connect(path)
    except sqlite3.Error:
        return None
    try:
        return database.read_motion_durations(con, key)
    except sqlite3.DatabaseError:  # a damaged cache is recomputed
        return None
    finally:
        con.close()


def _write(path: Path, key: str, scenario: str, rows: database.StoredDurations) -> None:
    """Store ``rows``; a cache that cannot be written is left alone (the durations are used
    all the same)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        con = sqlite3.connect(path)
    except (OSError, sqlite3.Error):
        return
    try:
        database.write_motion_durations(con, key, scenario, rows)
    except sqlite3.DatabaseError:
        pass
    finally:
        con.close()
