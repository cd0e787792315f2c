"""The planning domain: end-effectors, workspaces and, per object, the arcs of its state graph.

A :class:`Domain` (:class:`EndEffector`, :class:`Workspace`, :class:`ObjectSpec` with its
:class:`State` and :class:`Arc` values) is what the planner works on, and holds no MuJoCo. It
comes from a configuration database (:mod:`mhandling.io.database`) or a domain JSON file
(:func:`load_domain_json`, format ``mhandling-domain/1``). Durations in seconds. See
docs/scenarios.md#the-planning-domain.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import Any

from mhandling.errors import DomainError, InputError, excerpt
from mhandling.io import jsonout
from mhandling.io.checks import (
    MAX_CAPACITY,
    MAX_TIME,
    Reader,
    check_tree,
    known,
    load_json,
)

DOMAIN_FORMAT = "mhandling-domain/1"


class ArcKind(StrEnum):
    """The two kinds of arcs of an object graph."""

    TRANSITION = "transition"  #: hand-over between two end-effectors in one workspace
    DISPLACEMENT = "displacement"  #: same end-effector and grasp, another workspace


@dataclass(frozen=True, order=True)
class State:
    """An object state ``S(e, g, w)``."""

    ee: str
    grasp: str
    workspace: str

    def to_json(self) -> dict[str, str]:
        return {"ee": self.ee, "grasp": self.grasp, "workspace": self.workspace}

    def __str__(self) -> str:
        return f"{self.ee}/{self.grasp}@{self.workspace}"


@dataclass(frozen=True)
class Arc:
    """A directed arc of an object graph with its expected duration ``W`` in [s]."""

    source: State
    target: State
    duration: float

    @property
    def kind(self) -> ArcKind:
        return ArcKind.TRANSITION if self.source.ee != self.target.ee else ArcKind.DISPLACEMENT

    @property
    def key(self) -> tuple[State, State]:
        return (self.source, self.target)

    def to_json(self) -> dict[str, Any]:
        return {
            "from": self.source.to_json(),
            "to": self.target.to_json(),
            "duration": self.duration,
        }

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}"


@dataclass(frozen=True)
class EndEffector:
    """Anything that holds objects: a hand, a table, a conveyor belt, a mobile robot.

    Attributes:
        name: Unique name.
        kind: Free-form kind (``arm``, ``table``, ``conveyor``, ``mobile``, ...).
        movable: Whether it can carry an object to another workspace.
        capacity: How many objects it holds at once (at least one).
        home: Workspace where a movable end-effector starts, or ``None`` (starts anywhere).
        travel: Empty-travel durations [s] between workspaces, as listed; use
            :meth:`Domain.travel_time` for the shortest chain of listed ones.
        draws_back: An arm that draws back after letting an object go, where another such arm
            may come next: it starts travelling to take an object that another one put down
            in the same workspace only once that one has let go and drawn back (the end of
            the transition that put it there), as the executor runs it. The motion durations
            set it on the arms (:meth:`Domain.drawing_back`); the nominal domains leave it
            unset, so that the paper's plans stay as they are.
    """

    name: str
    kind: str
    movable: bool
    capacity: int
    home: str | None = None
    travel: Mapping[tuple[str, str], float] = field(default_factory=dict)
    draws_back: bool = False

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "name": self.name,
            "kind": self.kind,
            "movable": self.movable,
            "capacity": self.capacity,
            "home": self.home,
        }
        if self.movable:
            out["travel"] = [
                {"from": a, "to": b, "duration": d} for (a, b), d in sorted(self.travel.items())
            ]
        if self.draws_back:
            out["draws_back"] = True
        return out


@dataclass(frozen=True)
class Workspace:
    """A named region where end-effectors meet; ``region`` is an axis-aligned box [m]."""

    name: str
    region: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None

    @property
    def centre(self) -> tuple[float, float, float] | None:
        if self.region is None:
            return None
        lo, hi = self.region
        return (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2]))

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name}
        if self.region is not None:
            out["region"] = {"min": list(self.region[0]), "max": list(self.region[1])}
        return out


@dataclass(frozen=True)
class ObjectSpec:
    """One object of the queue: its release time [s], initial and goal states and graph arcs."""

    name: str
    release: float
    initial: State
    goal: State
    arcs: tuple[Arc, ...]
    type: str | None = None

    def states(self) -> set[State]:
        """The nodes of the object's graph: every state that an arc touches."""
        out: set[State] = set()
        for arc in self.arcs:
            out.add(arc.source)
            out.add(arc.target)
        return out

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name}
        if self.type is not None:
            out["type"] = self.type
        out.update(
            {
                "release": self.release,
                "initial": self.initial.to_json(),
                "goal": self.goal.to_json(),
                "arcs": [a.to_json() for a in self.arcs],
            }
        )
        return out


@dataclass(frozen=True)
class Domain:
    """A whole planning problem: end-effectors, workspaces and the queue of objects."""

    scenario: str
    end_effectors: tuple[EndEffector, ...]
    workspaces: tuple[Workspace, ...]
    objects: tuple[ObjectSpec, ...]
    _travel_cache: dict[str, dict[tuple[str, str], float]] = field(
        default_factory=dict, init=False, repr=False, compare=False, hash=False
    )

    def check(self, source: str = "<domain>") -> Domain:
        """Raise :class:`DomainError` when inconsistent; return ``self`` otherwise."""
        check_domain(self, source)
        return self

    @property
    def ee_by_name(self) -> dict[str, EndEffector]:
        return {e.name: e for e in self.end_effectors}

    def ee(self, name: str) -> EndEffector:
        for e in self.end_effectors:
            if e.name == name:
                return e
        raise KeyError(name)

    def object(self, name: str) -> ObjectSpec:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(name)

    def travel_time(self, ee: str, source: str | None, target: str) -> float:
        """Empty-travel time [s] of ``ee`` from workspace ``source`` to ``target``.

        The shortest chain of the listed travel durations; for the same workspace the listed
        duration from it to itself (an arm going from where it let one object go to where it
        takes the next; motion durations list it), else 0; 0 when ``source`` is ``None`` (an
        end-effector with no home starts where it is needed); ``inf`` when the target cannot be
        reached.
        """
        if source is None:
            return 0.0
        if source == target:
            return self.ee(ee).travel.get((source, target), 0.0)
        table = self._travel_cache.get(ee)
        if table is None:
            table = _all_pairs(self.ee(ee).travel)
            self._travel_cache[ee] = table
        return table.get((source, target), math.inf)

    def with_durations(
        self,
        arcs: Mapping[tuple[str, State, State], float],
        travel: Mapping[tuple[str, str, str], float],
        without: Collection[tuple[str, State, State]] = (),
    ) -> Domain:
        """The same domain with other durations [s]: ``arcs`` by ``(object, source,
        target)``, ``travel`` by ``(end-effector, from, to)`` (a workspace to itself too).
        Arcs and travel not listed keep theirs; the arcs ``without`` are left out."""
        drop = set(without)
        objects = tuple(
            replace(
                o,
                arcs=tuple(
                    replace(a, duration=arcs[(o.name, a.source, a.target)])
                    if (o.name, a.source, a.target) in arcs
                    else a
                    for a in o.arcs
                    if (o.name, a.source, a.target) not in drop
                ),
            )
            for o in self.objects
        )
        ees = []
        for e in self.end_effectors:
            table = dict(e.travel)
            table.update({(a, b): d for (name, a, b), d in travel.items() if name == e.name})
            ees.append(replace(e, travel=table))
        return Domain(self.scenario, tuple(ees), self.workspaces, objects)

    def drawing_back(self, kind: str = "arm") -> Domain:
        """The same domain with :attr:`EndEffector.draws_back` set on the end-effectors of
        ``kind``."""
        ees = tuple(
            replace(e, draws_back=True) if e.kind == kind else e for e in self.end_effectors
        )
        return Domain(self.scenario, ees, self.workspaces, self.objects)

    def with_objects(self, objects: Iterable[ObjectSpec]) -> Domain:
        """The same factory with another queue of objects."""
        return Domain(self.scenario, self.end_effectors, self.workspaces, tuple(objects))

    def to_json(self) -> dict[str, Any]:
        return {
            "format": DOMAIN_FORMAT,
            "scenario": self.scenario,
            "end_effectors": [e.to_json() for e in self.end_effectors],
            "workspaces": [w.to_json() for w in self.workspaces],
            "objects": [o.to_json() for o in self.objects],
        }

    def dump(self, path: str | Path) -> None:
        """Write the domain as strict JSON (no NaN or Infinity; :mod:`mhandling.io.jsonout`)."""
        jsonout.write(path, self.to_json())


def _all_pairs(travel: Mapping[tuple[str, str], float]) -> dict[tuple[str, str], float]:
    """All-pairs shortest chains of directed travel durations (Floyd-Warshall, few nodes)."""
    nodes = sorted({a for a, _ in travel} | {b for _, b in travel})
    dist: dict[tuple[str, str], float] = {}
    for (a, b), d in travel.items():
        dist[(a, b)] = min(d, dist.get((a, b), math.inf))
    for k in nodes:
        for i in nodes:
            dik = dist.get((i, k))
            if dik is None:
                continue
            for j in nodes:
                dkj = dist.get((k, j))
                if dkj is None or i == j:
                    continue
                if dik + dkj < dist.get((i, j), math.inf):
                    dist[(i, j)] = dik + dkj
    return dist


# --------------------------------------------------------------------------- checks


def check_domain(domain: Domain, source: str) -> None:
    """Raise :class:`DomainError` naming the entry when the domain is inconsistent: names,
    references, the two kinds of arcs, durations in ``[0, MAX_TIME]``, capacities in
    ``[1, MAX_CAPACITY]`` and no end-effector holding more objects at t = 0 than its
    capacity."""
    ees: dict[str, EndEffector] = {}
    for i, e in enumerate(domain.end_effectors):
        entry = f"end_effectors[{i}] ({e.name})"
        if e.name in ees:
            raise DomainError(source, entry, f"duplicate end-effector name {excerpt(e.name)}")
        if not 1 <= e.capacity <= MAX_CAPACITY:
            raise DomainError(
                source,
                entry,
                f"capacity must be at least 1 and at most {MAX_CAPACITY}, got {e.capacity}"
                if e.capacity >= 1
                else f"capacity must be at least 1, got {e.capacity}",
            )
        ees[e.name] = e
    wss: set[str] = set()
    for i, w in enumerate(domain.workspaces):
        if w.name in wss:
            raise DomainError(
                source, f"workspaces[{i}]", f"duplicate workspace name {excerpt(w.name)}"
            )
        wss.add(w.name)
    for e in domain.end_effectors:
        entry = f"end_effector {e.name}"
        if e.home is not None and e.home not in wss:
            raise DomainError(
                source, entry, f"home {excerpt(e.home)} is not a workspace ({_choices(wss)})"
            )
        for (a, b), d in e.travel.items():
            for ws in (a, b):
                if ws not in wss:
                    raise DomainError(source, f"{entry} travel", f"unknown workspace {excerpt(ws)}")
            _check_duration(d, source, f"{entry} travel {a}->{b}")
    names: set[str] = set()
    graphs: dict[int, set[State]] = {}  # objects that share their arcs are checked once
    held: dict[str, list[str]] = {}
    for i, o in enumerate(domain.objects):
        entry = f"objects[{i}] ({o.name})"
        if o.name in names:
            raise DomainError(source, entry, f"duplicate object name {excerpt(o.name)}")
        names.add(o.name)
        _check_duration(o.release, source, f"{entry} release")
        states = graphs.get(id(o.arcs))
        if states is None:
            _check_arcs(o, entry, ees, wss, source)
            states = graphs[id(o.arcs)] = o.states()
        for label, st in (("initial", o.initial), ("goal", o.goal)):
            _check_state(st, ees, wss, source, f"{entry} {label}")
            if st not in states and o.initial != o.goal:
                raise DomainError(
                    source, f"{entry} {label}", f"state {st} is not a node of the object's graph"
                )
        holders = held.setdefault(o.initial.ee, [])
        holders.append(o.name)
        capacity = ees[o.initial.ee].capacity
        if len(holders) > capacity:
            who = [x.name for x in domain.objects if x.initial.ee == o.initial.ee]
            raise DomainError(
                source,
                f"{entry} initial",
                f"end-effector {o.initial.ee} holds {len(who)} objects at t=0 "
                f"({known(who, limit=6).removeprefix('known: ')}) but its capacity is {capacity}",
            )


def _check_arcs(
    o: ObjectSpec, entry: str, ees: Mapping[str, EndEffector], wss: set[str], source: str
) -> None:
    seen: set[tuple[State, State]] = set()
    for j, arc in enumerate(o.arcs):
        aentry = f"{entry} arcs[{j}] ({arc})"
        for st in (arc.source, arc.target):
            _check_state(st, ees, wss, source, aentry)
        _check_duration(arc.duration, source, aentry)
        if arc.key in seen:
            raise DomainError(source, aentry, "duplicate arc")
        seen.add(arc.key)
        s, t = arc.source, arc.target
        if s.workspace == t.workspace:
            if s.ee == t.ee:
                raise DomainError(
                    source, aentry, "an arc inside one workspace must change end-effector"
                )
        else:
            if s.ee != t.ee or s.grasp != t.grasp:
                raise DomainError(
                    source,
                    aentry,
                    "an arc between workspaces must keep its end-effector and grasp",
                )
            if not ees[s.ee].movable:
                raise DomainError(
                    source, aentry, f"end-effector {s.ee} is not movable and cannot displace"
                )


def _check_state(
    st: State, ees: Mapping[str, EndEffector], wss: set[str], source: str, entry: str
) -> None:
    if st.ee not in ees:
        raise DomainError(source, entry, f"unknown end-effector {excerpt(st.ee)} ({_choices(ees)})")
    if st.workspace not in wss:
        raise DomainError(
            source, entry, f"unknown workspace {excerpt(st.workspace)} ({_choices(wss)})"
        )
    if not st.grasp:
        raise DomainError(source, entry, "empty grasp name")


def _check_duration(value: object, source: str, entry: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DomainError(source, entry, f"duration must be a number, got {excerpt(value)}")
    if not math.isfinite(value) or value < 0:
        raise DomainError(
            source, entry, f"duration must be finite and non-negative, got {excerpt(value)}"
        )
    if value > MAX_TIME:
        raise DomainError(source, entry, f"duration must be at most {MAX_TIME:g} s, got {value:g}")


def _choices(names: Iterable[str]) -> str:
    return known(names, sort=True)


# --------------------------------------------------------------------------- JSON


def load_domain_json(path: str | Path) -> Domain:
    """Read a ``mhandling-domain/1`` file; raise :class:`DomainError` on any defect."""
    return domain_from_json(load_json(path, DomainError), str(path))


def read_json(path: str | Path, error: type[InputError]) -> Any:
    """Parse a JSON file, turning every defect into ``error(path, entry, problem)`` (kept for
    callers of earlier releases: :func:`mhandling.io.checks.load_json` and
    :func:`mhandling.io.checks.check_tree`)."""
    data = load_json(path, error)
    check_tree(data, str(path), error)
    return data


def domain_from_json(data: Any, source: str) -> Domain:
    """Build a :class:`Domain` from parsed JSON, naming the entry of any defect."""
    check_tree(data, source, DomainError)
    r = _Reader(source)
    top = r.mapping(data, "")
    fmt = top.get("format")
    if fmt != DOMAIN_FORMAT:
        raise DomainError(
            source, "format", f"unknown format tag {excerpt(fmt)}, expected {DOMAIN_FORMAT!r}"
        )
    scenario = r.name(r.require(top, "scenario", ""), "scenario")
    ees = []
    for i, raw in enumerate(r.seq(r.require(top, "end_effectors", ""), "end_effectors")):
        entry = f"end_effectors[{i}]"
        m = r.mapping(raw, entry)
        name = r.name(r.require(m, "name", entry), f"{entry}.name")
        entry = f"{entry} ({name})"
        capacity = r.integer(
            m.get("capacity", 1), entry, minimum=1, maximum=MAX_CAPACITY, what="capacity"
        )
        movable = r.flag(m.get("movable", False), f"{entry}.movable")
        home = r.optional_name(m.get("home"), f"{entry}.home")
        travel: dict[tuple[str, str], float] = {}
        for j, t in enumerate(r.seq(m.get("travel", []), f"{entry}.travel")):
            te = f"{entry}.travel[{j}]"
            tm = r.mapping(t, te)
            a = r.name(r.require(tm, "from", te), f"{te}.from")
            b = r.name(r.require(tm, "to", te), f"{te}.to")
            d = r.require(tm, "duration", te)
            _check_duration(d, source, f"{te}.duration")
            travel[(a, b)] = float(d)
        kind = r.name(m.get("kind", "end_effector"), f"{entry}.kind")
        draws_back = m.get("draws_back", False)
        if not isinstance(draws_back, bool):
            raise DomainError(source, f"{entry}.draws_back", "must be true or false")
        ees.append(EndEffector(name, kind, movable, capacity, home, travel, draws_back))
    wss = []
    for i, raw in enumerate(r.seq(r.require(top, "workspaces", ""), "workspaces")):
        entry = f"workspaces[{i}]"
        m = r.mapping(raw, entry)
        name = r.name(r.require(m, "name", entry), f"{entry}.name")
        region = None
        if "region" in m:
            reg = r.mapping(m["region"], f"{entry}.region")
            lo = r.vec3(r.require(reg, "min", f"{entry}.region"), f"{entry}.region.min")
            hi = r.vec3(r.require(reg, "max", f"{entry}.region"), f"{entry}.region.max")
            region = (lo, hi)
        wss.append(Workspace(name, region))
    objs = []
    shared: dict[tuple[Arc, ...], tuple[Arc, ...]] = {}
    for i, raw in enumerate(r.seq(r.require(top, "objects", ""), "objects")):
        entry = f"objects[{i}]"
        m = r.mapping(raw, entry)
        name = r.name(r.require(m, "name", entry), f"{entry}.name")
        entry = f"{entry} ({name})"
        release = r.require(m, "release", entry)
        _check_duration(release, source, f"{entry}.release")
        initial = r.state(r.require(m, "initial", entry), f"{entry}.initial")
        goal = r.state(r.require(m, "goal", entry), f"{entry}.goal")
        arcs = []
        for j, a in enumerate(r.seq(r.require(m, "arcs", entry), f"{entry}.arcs")):
            ae = f"{entry}.arcs[{j}]"
            am = r.mapping(a, ae)
            s = r.state(r.require(am, "from", ae), f"{ae}.from")
            t = r.state(r.require(am, "to", ae), f"{ae}.to")
            d = r.require(am, "duration", ae)
            _check_duration(d, source, f"{ae}.duration")
            arcs.append(Arc(s, t, float(d)))
        otype = r.optional_name(m.get("type"), f"{entry}.type")
        # objects with the same arcs share one tuple, so that planners share their graphs
        arcs_t = shared.setdefault(tuple(arcs), tuple(arcs))
        objs.append(ObjectSpec(name, float(release), initial, goal, arcs_t, otype))
    return Domain(scenario, tuple(ees), tuple(wss), tuple(objs)).check(source)


class _Reader(Reader):
    """The typed accessors of :mod:`mhandling.io.checks`, raising :class:`DomainError`."""

    def __init__(self, source: str) -> None:
        super().__init__(source, DomainError, mapping_word="object")

    def vec3(self, value: Any, entry: str) -> tuple[float, float, float]:
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(entry, f"expected three numbers, got {excerpt(value)}")
        x, y, z = self.vec(value, entry)
        return (x, y, z)

    def state(self, value: Any, entry: str) -> State:
        m = self.mapping(value, entry)
        return State(
            self.name(self.require(m, "ee", entry), f"{entry}.ee"),
            self.name(self.require(m, "grasp", entry), f"{entry}.grasp"),
            self.name(self.require(m, "workspace", entry), f"{entry}.workspace"),
        )
