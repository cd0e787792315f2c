"""Scenario files (``format: mhandling-scenario/1``): a factory and its queue of objects in YAML.

:func:`load_scenario` reads and checks one into a :class:`Scenario` (sections
``object_types``, ``end_effectors``, ``workspaces``, ``exchanges``, ``objects``);
:meth:`Scenario.move_time` estimates a move's duration ``W_ij``. Lengths in metres, times in
seconds, speeds in m/s, angles in degrees. See docs/scenarios.md#scenario-files.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from mhandling.errors import ScenarioError, excerpt
from mhandling.geometry import Box, derive_regions, distance
from mhandling.io.checks import (
    MAX_CAPACITY,
    MAX_COORD,
    MAX_DERIVE_CUBOIDS,
    Reader,
    check_tree,
    known,
    load_yaml,
)

SCENARIO_FORMAT = "mhandling-scenario/1"

#: kind -> (movable, active) defaults
KINDS: dict[str, tuple[bool, bool]] = {
    "arm": (True, True),
    "hand": (True, True),
    "mobile": (True, False),
    "mobile_manipulator": (True, True),
    "conveyor": (True, False),
    "table": (False, False),
    "shelf": (False, False),
}
PLANAR_KINDS = {"mobile", "mobile_manipulator"}


@dataclass(frozen=True)
class GraspApproach:
    """How a gripper takes an object with one grasp, in the object's frame (so that it follows
    the object's orientation in each state). Every field is optional.

    Attributes:
        direction: The gripper's approach (its tcp z axis, pointing into the object); None:
            from the faces the grasp covers (top: the object's -z; side: horizontal, from the
            arm's base).
        closing: The fingers' closing axis; None: the object's y for a top approach, across
            its axis for a side one (made perpendicular to ``direction``).
        point: Where the tcp goes [m]; None: the model's ``grasp_centre`` site.
        tilt: For an approach from the arm's base (``direction`` None, side faces), how far
            it points down from the horizontal [deg].
    """

    direction: tuple[float, float, float] | None = None
    closing: tuple[float, float, float] | None = None
    point: tuple[float, float, float] | None = None
    tilt: float = 0.0


@dataclass(frozen=True)
class ObjectType:
    name: str
    grasps: Mapping[str, frozenset[str]]  #: grasp -> faces of the object it covers
    model: str | None = None
    #: grasp -> (roll, pitch, yaw) [deg] of the object resting on a surface with that grasp
    orientations: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)
    #: grasp -> how a gripper takes the object with it (grasps not listed: the defaults)
    approaches: Mapping[str, GraspApproach] = field(default_factory=dict)


@dataclass(frozen=True)
class EESpec:
    """One end-effector of a scenario (the fields' meaning: docs/scenarios.md#scenario-files)."""

    name: str
    kind: str
    movable: bool
    active: bool
    capacity: int
    speed: float
    empty_speed: float
    move_overhead: float
    handling_time: float
    reach: tuple[Box, ...]
    grasps: Mapping[str, tuple[str, ...]]
    home: str | None = None
    routes: tuple[tuple[str, str], ...] | None = None
    model: str | None = None
    base: tuple[float, float, float, float] | None = None
    length: float | None = None  #: belt length of a conveyor [m] (default: the model's)
    #: further pieces of a non-movable end-effector made of several (two workbench ends)
    more_bases: tuple[tuple[float, float, float, float], ...] = ()

    @property
    def bases(self) -> tuple[tuple[float, float, float, float], ...]:
        return ((self.base,) if self.base is not None else ()) + self.more_bases


@dataclass(frozen=True)
class WorkspaceSpec:
    name: str
    box: Box
    reached_by: frozenset[str]
    derived: bool = False


@dataclass(frozen=True)
class StateSpec:
    ee: str
    grasp: str
    workspace: str
    position: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class ObjectEntry:
    name: str
    type: str
    release: float
    initial: StateSpec
    goal: StateSpec


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; ``source`` is the file it was read from."""

    name: str
    description: str
    object_types: Mapping[str, ObjectType]
    end_effectors: tuple[EESpec, ...]
    workspaces: tuple[WorkspaceSpec, ...]
    objects: tuple[ObjectEntry, ...]
    allow: frozenset[tuple[str, str, str, str]] = frozenset()
    deny: frozenset[tuple[str, str, str, str]] = frozenset()
    source: str = "<scenario>"
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @cached_property
    def _ee_by_name(self) -> dict[str, EESpec]:
        return {e.name: e for e in self.end_effectors}

    @cached_property
    def _ws_by_name(self) -> dict[str, WorkspaceSpec]:
        return {w.name: w for w in self.workspaces}

    def ee(self, name: str) -> EESpec:
        return self._ee_by_name[name]

    def workspace(self, name: str) -> WorkspaceSpec:
        return self._ws_by_name[name]

    def reaches(self, ee: str, ws: str) -> bool:
        return ee in self.workspace(ws).reached_by

    def move_time(self, ee: EESpec, a: str, b: str, *, loaded: bool = True) -> float:
        """Estimated duration [s] of a move of ``ee`` from workspace ``a`` to ``b``:
        ``move_overhead + d(a, b) / speed`` (``empty_speed`` unless ``loaded``), with ``d`` the
        distance between the workspace centres (in the floor plane for mobile robots)."""
        d = distance(
            self.workspace(a).box.centre,
            self.workspace(b).box.centre,
            planar=ee.kind in PLANAR_KINDS,
        )
        return ee.move_overhead + d / (ee.speed if loaded else ee.empty_speed)

    def handling_time(self, giver: str, taker: str) -> float:
        """Duration [s] of a grasp transition from ``giver`` to ``taker``, grasp and release:
        the sum of their ``handling_time``."""
        return self.ee(giver).handling_time + self.ee(taker).handling_time

    def exchangeable(self, otype: str, ei: str, ga: str, ej: str, gb: str) -> bool:
        """Whether ``ei`` holding with ``ga`` can hand an object of ``otype`` to ``ej`` with
        ``gb`` (and back)."""
        if ei == ej:
            return False
        pair = (ei, ga, ej, gb)
        if pair in self.deny:
            return False
        if pair in self.allow:
            return True
        a, b = self.ee(ei), self.ee(ej)
        if not (a.active or b.active):
            return False
        faces = self.object_types[otype].grasps
        return not (faces[ga] & faces[gb])


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file; raise :class:`ScenarioError` naming the entry."""
    return scenario_from_dict(load_yaml(path, ScenarioError), str(path))


class _Reader(Reader):
    """The typed accessors of :mod:`mhandling.io.checks`, raising :class:`ScenarioError`."""

    def __init__(self, source: str) -> None:
        super().__init__(source, ScenarioError)

    def named(self, v: Any, entry: str) -> tuple[dict[str, Any], str, str]:
        """A list item with a ``name``: the mapping, the name, and the entry ``E[i] (name)``."""
        m = self.mapping(v, entry)
        name = self.name(self.need(m, "name", entry), f"{entry}.name")
        return m, name, f"{entry} ({name})"

    def box(self, v: Any, entry: str) -> Box:
        m = self.mapping(v, entry, ("min", "max"))
        lo = self.vec(self.need(m, "min", entry), f"{entry}.min")
        hi = self.vec(self.need(m, "max", entry), f"{entry}.max")
        if any(lo[i] >= hi[i] for i in range(3)):
            raise self.fail(entry, f"min {list(lo)} must be below max {list(hi)} on every axis")
        return Box((lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2]))


def _approach(r: _Reader, raw: Any, entry: str) -> GraspApproach:
    """One ``approaches`` entry of an object type (see :class:`GraspApproach`)."""
    m = r.mapping(raw, entry, ("direction", "closing", "point", "tilt"))
    axes: dict[str, tuple[float, float, float] | None] = {}
    for key in ("direction", "closing", "point"):
        if m.get(key) is None:
            axes[key] = None
            continue
        v = r.vec(m[key], f"{entry}.{key}")
        if key != "point" and math.hypot(*v) < 1e-9:
            raise r.fail(f"{entry}.{key}", "must not be the zero vector")
        axes[key] = (v[0], v[1], v[2])
    d, c = axes["direction"], axes["closing"]
    if d is not None and c is not None:
        cross = (d[1] * c[2] - d[2] * c[1], d[2] * c[0] - d[0] * c[2], d[0] * c[1] - d[1] * c[0])
        if math.hypot(*cross) < 1e-6 * math.hypot(*d) * math.hypot(*c):
            raise r.fail(f"{entry}.closing", "must not be parallel to the direction")
    tilt = r.number(m.get("tilt", 0.0), f"{entry}.tilt", minimum=None)
    if not -90.0 < tilt < 90.0:
        raise r.fail(f"{entry}.tilt", f"must lie between -90 and 90 degrees, got {tilt:g}")
    if tilt and d is not None:
        raise r.fail(f"{entry}.tilt", "applies only without a direction")
    return GraspApproach(axes["direction"], c, axes["point"], tilt)


def _bases(r: _Reader, raw: Any, entry: str, movable: bool) -> dict[str, Any]:
    """``base: [x, y, z, yaw]``, or a list of them for a non-movable end-effector in pieces."""
    if raw is None:
        return {"base": None}
    if isinstance(raw, list) and raw and all(isinstance(b, list) for b in raw):
        if movable and len(raw) > 1:
            raise r.fail(entry, "a movable end-effector has one base")
        poses = [tuple(r.vec(b, f"{entry}[{i}]", 4)) for i, b in enumerate(raw)]
        return {"base": poses[0], "more_bases": tuple(poses[1:])}
    return {"base": tuple(r.vec(raw, entry, 4))}


EE_KEYS = (
    "name",
    "kind",
    "model",
    "base",
    "capacity",
    "movable",
    "active",
    "speed",
    "empty_speed",
    "move_overhead",
    "handling_time",
    "reach",
    "home",
    "routes",
    "grasps",
    "length",
)
TOP_KEYS = (
    "format",
    "name",
    "description",
    "object_types",
    "end_effectors",
    "workspaces",
    "exchanges",
    "objects",
    "layout",
)


def scenario_from_dict(data: Any, source: str) -> Scenario:
    """Validate parsed YAML into a :class:`Scenario`: first the limits of
    :func:`~mhandling.io.checks.check_tree`, then every field's type, range and references."""
    check_tree(data, source, ScenarioError)
    r = _Reader(source)
    top = r.mapping(data, "", TOP_KEYS)
    fmt = top.get("format", SCENARIO_FORMAT)
    if fmt != SCENARIO_FORMAT:
        raise r.fail("format", f"unknown format tag {excerpt(fmt)}, expected {SCENARIO_FORMAT!r}")
    name = r.name(r.need(top, "name", ""), "name")
    description = r.text(top.get("description", ""), "description")
    for section in ("object_types", "end_effectors", "workspaces", "objects"):
        r.need(top, section, "")

    otypes: dict[str, ObjectType] = {}
    for tname, raw in r.named_mapping(top["object_types"], "object_types").items():
        entry = f"object_types.{tname}"
        m = r.mapping(raw, entry, ("model", "grasps", "orientations", "approaches"))
        faces_of: dict[str, frozenset[str]] = {}
        for g, faces in r.named_mapping(r.need(m, "grasps", entry), f"{entry}.grasps").items():
            fl = r.seq(faces, f"{entry}.grasps.{g}")
            if not fl:
                raise r.fail(f"{entry}.grasps.{g}", "a grasp must cover at least one face")
            faces_of[g] = frozenset(r.name(f, f"{entry}.grasps.{g}") for f in fl)
        if not faces_of:
            raise r.fail(f"{entry}.grasps", "no grasps")
        turns: dict[str, tuple[float, float, float]] = {}
        for g, rpy in r.mapping(m.get("orientations", {}) or {}, f"{entry}.orientations").items():
            if g not in faces_of:
                raise r.fail(
                    f"{entry}.orientations", f"unknown grasp {excerpt(g)} ({known(faces_of)})"
                )
            v = r.vec(rpy, f"{entry}.orientations.{g}")
            turns[g] = (v[0], v[1], v[2])
        approaches: dict[str, GraspApproach] = {}
        for g, a in r.mapping(m.get("approaches", {}) or {}, f"{entry}.approaches").items():
            if g not in faces_of:
                raise r.fail(
                    f"{entry}.approaches", f"unknown grasp {excerpt(g)} ({known(faces_of)})"
                )
            approaches[g] = _approach(r, a, f"{entry}.approaches.{g}")
        model = r.optional_name(m.get("model"), f"{entry}.model")
        otypes[tname] = ObjectType(tname, faces_of, model, turns, approaches)

    raw_ees = r.seq(top["end_effectors"], "end_effectors")
    if not raw_ees:
        raise r.fail("end_effectors", "no end-effectors")
    pending: list[tuple[str, dict[str, Any], dict[str, Any]]] = []
    names: set[str] = set()
    for i, raw in enumerate(raw_ees):
        m, ename, entry = r.named(raw, f"end_effectors[{i}]")
        r.mapping(m, entry, EE_KEYS)
        if ename in names:
            raise r.fail(entry, f"duplicate end-effector name {excerpt(ename)}")
        names.add(ename)
        kind = r.name(r.need(m, "kind", entry), f"{entry}.kind")
        if kind not in KINDS:
            raise r.fail(f"{entry}.kind", f"unknown kind {excerpt(kind)} ({known(KINDS)})")
        movable, active = KINDS[kind]
        movable = r.flag(m.get("movable", movable), f"{entry}.movable")
        active = r.flag(m.get("active", active), f"{entry}.active")
        capacity = r.integer(
            m.get("capacity", 1), f"{entry}.capacity", minimum=1, maximum=MAX_CAPACITY
        )
        reach = tuple(
            r.box(b, f"{entry}.reach[{j}]")
            for j, b in enumerate(r.seq(r.need(m, "reach", entry), f"{entry}.reach"))
        )
        if not reach:
            raise r.fail(f"{entry}.reach", "at least one cuboid is needed")
        grasps_raw = r.named_mapping(r.need(m, "grasps", entry), f"{entry}.grasps")
        grasps: dict[str, tuple[str, ...]] = {}
        for tname, gl in grasps_raw.items():
            gentry = f"{entry}.grasps.{tname}"
            if tname not in otypes:
                raise r.fail(gentry, f"unknown object type {excerpt(tname)} ({known(otypes)})")
            gs = tuple(r.name(g, gentry) for g in r.seq(gl, gentry))
            for g in gs:
                if g not in otypes[tname].grasps:
                    raise r.fail(
                        gentry,
                        f"unknown grasp {excerpt(g)} of {tname} ({known(otypes[tname].grasps)})",
                    )
            if len(set(gs)) != len(gs):
                raise r.fail(gentry, "duplicate grasp")
            grasps[tname] = gs
        speed = r.number(m.get("speed", 0.5), f"{entry}.speed", positive=True, maximum=MAX_COORD)
        fields = dict(
            name=ename,
            kind=kind,
            movable=movable,
            active=active,
            capacity=capacity,
            speed=speed,
            empty_speed=r.number(
                m.get("empty_speed", speed),
                f"{entry}.empty_speed",
                positive=True,
                maximum=MAX_COORD,
            ),
            move_overhead=r.number(m.get("move_overhead", 0.5), f"{entry}.move_overhead"),
            handling_time=r.number(
                m.get("handling_time", 1.0 if active else 0.0), f"{entry}.handling_time"
            ),
            reach=reach,
            grasps=grasps,
            model=r.optional_name(m.get("model"), f"{entry}.model"),
            **_bases(r, m.get("base"), f"{entry}.base", movable),
            length=None
            if m.get("length") is None
            else r.number(m["length"], f"{entry}.length", positive=True, maximum=MAX_COORD),
        )
        pending.append((entry, m, fields))

    reach_map = {f["name"]: f["reach"] for _, _, f in pending}
    active_ees: set[str] = {f["name"] for _, _, f in pending if f["active"]}
    workspaces = _workspaces(r, top["workspaces"], reach_map, active_ees)
    ws_by_name = {w.name: w for w in workspaces}

    ees: list[EESpec] = []
    for entry, m, f in pending:
        home = None
        if "home" in m and m["home"] is not None:
            if not f["movable"]:
                raise r.fail(f"{entry}.home", "only movable end-effectors have a home")
            home = _locate(r, m["home"], f["name"], workspaces, ws_by_name, f"{entry}.home")
        routes = None
        if m.get("routes") is not None:
            rl = []
            for j, pair in enumerate(r.seq(m["routes"], f"{entry}.routes")):
                pe = f"{entry}.routes[{j}]"
                if not isinstance(pair, list) or len(pair) != 2:
                    raise r.fail(pe, f"expected [from, to], got {excerpt(pair)}")
                for ws in pair:
                    r.name(ws, pe, what="a workspace name")
                    if ws not in ws_by_name:
                        raise r.fail(
                            pe, f"unknown workspace {excerpt(ws)} ({known(ws_by_name, sort=True)})"
                        )
                    if f["name"] not in ws_by_name[ws].reached_by:
                        raise r.fail(pe, f"{f['name']} does not reach workspace {ws}")
                rl.append((pair[0], pair[1]))
            routes = tuple(rl)
        ees.append(EESpec(home=home, routes=routes, **f))

    ee_by = {e.name: e for e in ees}
    allow: set[tuple[str, str, str, str]] = set()
    deny: set[tuple[str, str, str, str]] = set()
    if top.get("exchanges") is not None:
        ex = r.mapping(top["exchanges"], "exchanges", ("allow", "deny"))
        for key, target in (("allow", allow), ("deny", deny)):
            for j, pair in enumerate(r.seq(ex.get(key, []), f"exchanges.{key}")):
                pe = f"exchanges.{key}[{j}]"
                if not isinstance(pair, list) or len(pair) != 2:
                    raise r.fail(pe, f"expected [EE.GRASP, EE.GRASP], got {excerpt(pair)}")
                parts = []
                for item in pair:
                    if not isinstance(item, str) or item.count(".") != 1:
                        raise r.fail(pe, f"expected EE.GRASP, got {excerpt(item)}")
                    e, g = item.split(".")
                    if e not in ee_by:
                        raise r.fail(pe, f"unknown end-effector {excerpt(e)} ({known(ee_by)})")
                    own = {gr for gs in ee_by[e].grasps.values() for gr in gs}
                    if g not in own:
                        raise r.fail(pe, f"{e} has no grasp {excerpt(g)} ({known(own, sort=True)})")
                    parts.append((e, g))
                (ea, ga), (eb, gb) = parts
                target.add((ea, ga, eb, gb))
                target.add((eb, gb, ea, ga))

    objects: list[ObjectEntry] = []
    onames: set[str] = set()
    for i, raw in enumerate(r.seq(top["objects"], "objects")):
        m, oname, entry = r.named(raw, f"objects[{i}]")
        r.mapping(m, entry, ("name", "type", "release", "initial", "goal"))
        if oname in onames:
            raise r.fail(entry, f"duplicate object name {excerpt(oname)}")
        onames.add(oname)
        otype = r.name(r.need(m, "type", entry), f"{entry}.type")
        if otype not in otypes:
            raise r.fail(f"{entry}.type", f"unknown object type {excerpt(otype)} ({known(otypes)})")
        release = r.number(m.get("release", 0.0), f"{entry}.release")
        states = []
        for label in ("initial", "goal"):
            se = f"{entry}.{label}"
            sm = r.mapping(r.need(m, label, entry), se, ("ee", "grasp", "workspace", "position"))
            ee = r.name(r.need(sm, "ee", se), f"{se}.ee")
            if ee not in ee_by:
                raise r.fail(f"{se}.ee", f"unknown end-effector {excerpt(ee)} ({known(ee_by)})")
            grasp = r.name(r.need(sm, "grasp", se), f"{se}.grasp")
            if grasp not in ee_by[ee].grasps.get(otype, ()):
                raise r.fail(
                    f"{se}.grasp",
                    f"{ee} has no grasp {excerpt(grasp)} for {otype} "
                    f"(it has: {', '.join(ee_by[ee].grasps.get(otype, ())) or 'none'})",
                )
            position = None
            if "workspace" in sm:
                ws = r.name(sm["workspace"], f"{se}.workspace")
                if ws not in ws_by_name:
                    raise r.fail(
                        f"{se}.workspace",
                        f"unknown workspace {excerpt(ws)} ({known(ws_by_name, sort=True)})",
                    )
                if ee not in ws_by_name[ws].reached_by:
                    raise r.fail(f"{se}.workspace", f"{ee} does not reach workspace {ws}")
            elif "position" in sm:
                p = r.vec(sm["position"], f"{se}.position")
                position = (p[0], p[1], p[2])
                ws = _locate(r, list(position), ee, workspaces, ws_by_name, f"{se}.position")
            else:
                raise r.fail(se, "needs a 'workspace' or a 'position'")
            states.append(StateSpec(ee, grasp, ws, position))
        objects.append(ObjectEntry(oname, otype, release, states[0], states[1]))

    return Scenario(
        name=name,
        description=description,
        object_types=otypes,
        end_effectors=tuple(ees),
        workspaces=workspaces,
        objects=tuple(objects),
        allow=frozenset(allow),
        deny=frozenset(deny),
        source=source,
        raw=top,
    )


def _workspaces(
    r: _Reader, raw: Any, reach: Mapping[str, tuple[Box, ...]], active: set[str]
) -> tuple[WorkspaceSpec, ...]:
    if isinstance(raw, dict):
        m = r.mapping(raw, "workspaces", ("derive", "names", "min_cover"))
        if m.get("derive") is not True:
            raise r.fail("workspaces", "give a list of workspaces or {derive: true}")
        min_cover = r.integer(
            m.get("min_cover", 2), "workspaces.min_cover", minimum=1, maximum=len(reach)
        )
        cuboids = sum(len(bs) for bs in reach.values())
        if cuboids > MAX_DERIVE_CUBOIDS:
            raise r.fail(
                "workspaces",
                f"deriving workspaces from {cuboids} reach cuboids, more than the limit of "
                f"{MAX_DERIVE_CUBOIDS}: give a list of workspaces",
            )
        regions = derive_regions(reach, min_cover, active)
        if not regions:
            raise r.fail(
                "workspaces", "no reachable cuboids of an active and another end-effector overlap"
            )
        named: dict[int, str] = {}
        for wname, point in r.named_mapping(m.get("names", {}) or {}, "workspaces.names").items():
            p = r.vec(point, f"workspaces.names.{wname}")
            hits = [k for k, reg in enumerate(regions) if reg.box.contains(p)]
            if not hits:
                raise r.fail(
                    f"workspaces.names.{wname}", f"point {list(p)} lies in no derived workspace"
                )
            k = min(hits, key=lambda k: regions[k].box.volume)
            if k in named:
                raise r.fail(
                    f"workspaces.names.{wname}", f"names the same workspace as {named[k]!r}"
                )
            named[k] = wname
        out = []
        counter = 1
        for k, reg in enumerate(regions):
            if k in named:
                wname = named[k]
            else:
                while f"w{counter}" in named.values():
                    counter += 1
                wname = f"w{counter}"
                counter += 1
            out.append(WorkspaceSpec(wname, reg.box, reg.reached_by, derived=True))
        return tuple(out)
    items = r.seq(raw, "workspaces")
    if not items:
        raise r.fail("workspaces", "no workspaces")
    out = []
    seen: set[str] = set()
    for i, w in enumerate(items):
        m, wname, entry = r.named(w, f"workspaces[{i}]")
        r.mapping(m, entry, ("name", "region", "reached_by"))
        if wname in seen:
            raise r.fail(entry, f"duplicate workspace name {excerpt(wname)}")
        seen.add(wname)
        box = r.box(r.need(m, "region", entry), f"{entry}.region")
        if m.get("reached_by") is not None:
            by = []
            for e in r.seq(m["reached_by"], f"{entry}.reached_by"):
                r.name(e, f"{entry}.reached_by", what="an end-effector name")
                if e not in reach:
                    raise r.fail(
                        f"{entry}.reached_by", f"unknown end-effector {excerpt(e)} ({known(reach)})"
                    )
                by.append(e)
            reached = frozenset(by)
        else:
            reached = frozenset(
                e for e, bs in reach.items() if any(b.contains(box.centre) for b in bs)
            )
        out.append(WorkspaceSpec(wname, box, reached))
    return tuple(out)


def _locate(
    r: _Reader,
    where: Any,
    ee: str,
    workspaces: Sequence[WorkspaceSpec],
    by_name: Mapping[str, WorkspaceSpec],
    entry: str,
) -> str:
    """A workspace name, or the smallest workspace reached by ``ee`` that contains a point."""
    if isinstance(where, str):
        ws = by_name.get(where)
        if ws is None:
            raise r.fail(
                entry, f"unknown workspace {excerpt(where)} ({known(w.name for w in workspaces)})"
            )
        if ee not in ws.reached_by:
            raise r.fail(entry, f"{ee} does not reach workspace {where}")
        return where
    p = r.vec(where, entry)
    hits = [w for w in workspaces if ee in w.reached_by and w.box.contains(p)]
    if not hits:
        raise r.fail(entry, f"point {list(p)} lies in no workspace that {ee} reaches")
    return min(hits, key=lambda w: w.box.volume).name
