"""The decision process of the handling environments as precomputed numpy tables (no Gymnasium,
no MuJoCo).

:class:`Enumeration` fixes the numbering of objects, states, end-effectors, workspaces and
actions once per environment; :class:`Bound` holds one concrete factory in that numbering
(durations, capacities, travel times, releases); :class:`DecisionCore` is the state machine
of one episode. Its rules are the validator's (:mod:`mhandling.plans.validate`), so every
valid plan is a valid action sequence: docs/environments.md#the-decision-process. Times [s].
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from mhandling.errors import EnumerationError
from mhandling.options import TIME_TOL
from mhandling.planning.domain import Domain, State


@dataclass(frozen=True)
class Enumeration:
    """The fixed numbering of one environment's spaces.

    ``arcs[k]`` is the arc of action ``k`` (for object ``act_obj[k]``), action ``n_arcs`` is
    *wait*. States are numbered per object: object ``i`` owns the global state indices
    ``state_offset[i] .. state_offset[i + 1] - 1``.
    """

    objects: tuple[str, ...]
    end_effectors: tuple[str, ...]
    movable: tuple[bool, ...]
    workspaces: tuple[str, ...]
    states: tuple[tuple[State, ...], ...]  #: per object, its states in a fixed order
    arcs: tuple[tuple[int, State, State], ...]  #: (object index, source, target) per action

    @classmethod
    def of(cls, domain: Domain) -> Enumeration:
        """The enumeration of a domain: its objects in queue order and their arcs, sorted."""
        states = []
        arcs: list[tuple[int, State, State]] = []
        for i, obj in enumerate(domain.objects):
            states.append(tuple(sorted(obj.states() | {obj.initial, obj.goal})))
            arcs += [(i, a.source, a.target) for a in sorted(obj.arcs, key=lambda a: a.key)]
        return cls(
            tuple(o.name for o in domain.objects),
            tuple(e.name for e in domain.end_effectors),
            tuple(e.movable for e in domain.end_effectors),
            tuple(w.name for w in domain.workspaces),
            tuple(states),
            tuple(arcs),
        )

    @property
    def n_arcs(self) -> int:
        return len(self.arcs)

    @property
    def n_actions(self) -> int:
        return len(self.arcs) + 1

    @property
    def wait_action(self) -> int:
        return len(self.arcs)


@dataclass(frozen=True)
class Bound:
    """One concrete factory in an :class:`Enumeration`'s numbering (arrays indexed by it)."""

    domain: Domain
    present: np.ndarray  #: bool per action: the arc exists in this factory
    duration: np.ndarray  #: [s] per action
    release: np.ndarray  #: [s] per object
    initial: np.ndarray  #: global state index per object
    goal: np.ndarray  #: global state index per object
    capacity: np.ndarray  #: per end-effector (0: absent from this factory)
    home: np.ndarray  #: workspace index per end-effector, ``n_ws`` for none
    travel: np.ndarray  #: [s] ``travel[e, from (n_ws: anywhere), to]``, ``inf`` if unreachable
    source: np.ndarray  #: per action its source's global state index, ``n_states`` if absent


class Tables:
    """The structural arrays of an enumeration, shared by every factory bound to it."""

    def __init__(self, en: Enumeration) -> None:
        self.en = en
        self.n_obj = len(en.objects)
        self.n_ee = len(en.end_effectors)
        self.n_ws = len(en.workspaces)
        self.ee_index = {name: k for k, name in enumerate(en.end_effectors)}
        self.ws_index = {name: k for k, name in enumerate(en.workspaces)}
        offsets = [0]
        self.state_index: list[dict[State, int]] = []
        for sts in en.states:
            self.state_index.append({s: offsets[-1] + j for j, s in enumerate(sts)})
            offsets.append(offsets[-1] + len(sts))
        self.n_states = offsets[-1]
        self.state_offset = np.array(offsets, dtype=np.int64)
        flat = [s for sts in en.states for s in sts]
        self.state_ee = np.array([self.ee_index[s.ee] for s in flat], dtype=np.int64)
        self.state_ws = np.array([self.ws_index[s.workspace] for s in flat], dtype=np.int64)
        self.state_of = flat
        n = en.n_arcs
        self.act_obj = np.empty(n, dtype=np.int64)
        self.act_src = np.empty(n, dtype=np.int64)
        self.act_tgt = np.empty(n, dtype=np.int64)
        self.arc_index: dict[tuple[int, State, State], int] = {}
        for k, (i, s, t) in enumerate(en.arcs):
            self.act_obj[k] = i
            self.act_src[k] = self.state_index[i][s]
            self.act_tgt[k] = self.state_index[i][t]
            self.arc_index[(i, s, t)] = k
        self.act_src_ee = self.state_ee[self.act_src]
        self.act_tgt_ee = self.state_ee[self.act_tgt]
        self.act_transition = self.act_src_ee != self.act_tgt_ee
        self.act_ws = self.state_ws[self.act_src]
        # index into the flattened readiness matrix of (taker, workspace); displacements point
        # at an extra row that is always ready
        self.act_ready = np.where(
            self.act_transition, self.act_tgt_ee * self.n_ws + self.act_ws, self.n_ee * self.n_ws
        )
        self.movable = np.array(en.movable, dtype=bool)

    def bind(self, domain: Domain) -> Bound:
        """The numbers of ``domain`` in this numbering; raise :class:`EnumerationError` when an
        object, end-effector, workspace or arc of it has no number."""
        en = self.en
        if tuple(o.name for o in domain.objects) != en.objects:
            raise EnumerationError(
                f"{domain.scenario}: objects {[o.name for o in domain.objects]} differ from the "
                f"environment's {list(en.objects)}"
            )
        present = np.zeros(en.n_arcs, dtype=bool)
        duration = np.zeros(en.n_arcs, dtype=np.float64)
        initial = np.empty(self.n_obj, dtype=np.int64)
        goal = np.empty(self.n_obj, dtype=np.int64)
        for i, obj in enumerate(domain.objects):
            for arc in obj.arcs:
                k = self.arc_index.get((i, arc.source, arc.target))
                if k is None:
                    raise EnumerationError(
                        f"{domain.scenario}: {obj.name}: arc {arc} has no action"
                    )
                present[k] = True
                duration[k] = arc.duration
            for out, st in ((initial, obj.initial), (goal, obj.goal)):
                j = self.state_index[i].get(st)
                if j is None:
                    raise EnumerationError(f"{domain.scenario}: {obj.name}: state {st} unknown")
                out[i] = j
        capacity = np.zeros(self.n_ee, dtype=np.int64)
        home = np.full(self.n_ee, self.n_ws, dtype=np.int64)
        travel = np.zeros((self.n_ee, self.n_ws + 1, self.n_ws), dtype=np.float64)
        for ee in domain.end_effectors:
            e = self.ee_index.get(ee.name)
            if e is None:
                raise EnumerationError(f"{domain.scenario}: end-effector {ee.name} unknown")
            capacity[e] = ee.capacity
            if ee.home is not None:
                home[e] = self.ws_index[ee.home]
            if ee.movable and ee.capacity == 1:
                for a, wa in enumerate(en.workspaces):
                    for b, wb in enumerate(en.workspaces):
                        travel[e, a, b] = domain.travel_time(ee.name, wa, wb)
        for w in domain.workspaces:
            if w.name not in self.ws_index:
                raise EnumerationError(f"{domain.scenario}: workspace {w.name} unknown")
        release = np.array([o.release for o in domain.objects], dtype=np.float64)
        source = np.where(present, self.act_src, self.n_states)
        return Bound(
            domain, present, duration, release, initial, goal, capacity, home, travel, source
        )


@dataclass(frozen=True)
class Executed:
    """One arc as the environment ran it: action, object index, start and end [s]."""

    action: int
    obj: int
    start: float
    end: float


class DecisionCore:
    """The state of one episode and its transitions (rules: docs/environments.md).

    Arrays: ``state`` (global state index per object; while moving, the source state),
    ``moving``, ``end`` (end time [s] of the running arc), ``delivered``, ``count`` (objects
    occupying each end-effector), ``free_at`` / ``free_ws`` (last release time and workspace of
    each end-effector; its home before the first), ``n_steps`` (arcs each object finished).
    ``startable[g]`` is true when an object in global state ``g`` may start an arc (released,
    not moving, not delivered); the last entry, for absent arcs, stays false. The next event
    is cached until the state changes.
    """

    def __init__(self, tables: Tables) -> None:
        self.tb = tables
        self.bound: Bound | None = None
        self.t = 0.0

    # ---------------------------------------------------------------- episode

    def reset(self, bound: Bound) -> None:
        tb = self.tb
        self.bound = bound
        self.t = 0.0
        self.state = bound.initial.copy()
        self.moving = np.zeros(tb.n_obj, dtype=bool)
        self.end = np.zeros(tb.n_obj)
        self.running = [-1] * tb.n_obj
        self.delivered = self.state == bound.goal
        self.count = np.bincount(tb.state_ee[self.state], minlength=tb.n_ee).astype(np.int64)
        self.free_at = np.zeros(tb.n_ee)
        self.free_ws = bound.home.copy()
        self.tracks = tb.movable & (bound.capacity == 1)
        by_name = {e.name: e for e in bound.domain.end_effectors}
        #: arms that draw back (EndEffector.draws_back): one taking an object that another
        #: put down in its workspace travels there only once that one has let go
        self.draws_back = np.array(
            [n in by_name and by_name[n].draws_back for n in tb.en.end_effectors], dtype=bool
        )
        self._not_tracks = np.repeat(~self.tracks[:, None], tb.n_ws, axis=1)
        # arrival time of each end-effector at each workspace once free (V3)
        self.arrive = bound.travel[np.arange(tb.n_ee), self.free_ws, :].copy()
        self._ready = np.ones((tb.n_ee + 1) * tb.n_ws, dtype=bool)
        self.startable = np.zeros(tb.n_states + 1, dtype=bool)
        self._ends: dict[int, float] = {}
        self._releases = sorted(
            (float(r), i) for i, r in enumerate(bound.release) if not self.delivered[i]
        )
        self._arrivals: dict[int, list[float]] = {}
        for e in np.flatnonzero(self.tracks & (self.count == 0)):
            self._set_arrivals(int(e))
        self.n_steps = np.zeros(tb.n_obj, dtype=np.int64)
        self.history: list[Executed] = []
        self._hist: dict[int, int] = {}  # object -> index in history of its running arc
        self.makespan: float | None = 0.0 if self.delivered.all() else None
        self._next: float | None = None
        self._release_due()

    def _set_arrivals(self, e: int) -> None:
        row = self.arrive[e]
        self._arrivals[e] = sorted(set(row[np.isfinite(row)].tolist()))

    def _release_due(self) -> None:
        rel = self._releases
        while rel and rel[0][0] <= self.t + TIME_TOL:
            _, i = rel.pop(0)
            if not self.moving[i] and not self.delivered[i]:
                self.startable[self.state[i]] = True

    # ---------------------------------------------------------------- rules

    def ready(self) -> np.ndarray:
        """Flattened ``(n_ee + 1) x n_ws`` booleans: end-effector ``e`` may take an object in
        workspace ``w`` now; the last row (for displacements) is always true."""
        b = self.bound
        assert b is not None
        tb = self.tb
        ok = self._ready[: tb.n_ee * tb.n_ws].reshape(tb.n_ee, tb.n_ws)  # a view, never pickled
        np.less_equal(self.arrive, self.t + TIME_TOL, out=ok)
        ok |= self._not_tracks
        ok &= (self.count < b.capacity)[:, None]
        return self._ready

    def arc_mask(self) -> np.ndarray:
        """Booleans per arc action: may it start now?"""
        tb = self.tb
        b = self.bound
        assert b is not None
        return self.startable[b.source] & self.ready()[tb.act_ready]

    def can_start(self, k: int) -> bool:
        """Whether arc action ``k`` may start now (the rule of :meth:`arc_mask`, one action)."""
        tb = self.tb
        b = self.bound
        assert b is not None
        if not self.startable[b.source[k]]:
            return False
        if not tb.act_transition[k]:
            return True
        e = tb.act_tgt_ee[k]
        if self.count[e] >= b.capacity[e]:
            return False
        return not self.tracks[e] or bool(self.arrive[e, tb.act_ws[k]] <= self.t + TIME_TOL)

    def next_event(self) -> float:
        """Time [s] of the next event after now, ``inf`` when none is pending."""
        if self._next is not None:
            return self._next
        t = self.t + TIME_TOL
        nxt = min(self._ends.values(), default=math.inf)
        if self._releases:
            nxt = min(nxt, self._releases[0][0])
        for arrivals in self._arrivals.values():
            k = bisect.bisect_right(arrivals, t)
            if k < len(arrivals) and arrivals[k] < nxt:
                nxt = arrivals[k]
        self._next = nxt
        return nxt

    # ---------------------------------------------------------------- transitions

    def start(self, k: int, end: float) -> None:
        """Start arc action ``k`` now; it ends at ``end`` [s] (from the backend)."""
        tb = self.tb
        i = int(tb.act_obj[k])
        self.moving[i] = True
        self.end[i] = end
        self._ends[i] = end
        self.running[i] = k
        self.startable[self.state[i]] = False
        if tb.act_transition[k]:
            e = int(tb.act_tgt_ee[k])
            self.count[e] += 1
            self._arrivals.pop(e, None)
        self._hist[i] = len(self.history)
        self.history.append(Executed(k, i, self.t, end))
        self._next = None

    def set_end(self, i: int, end: float) -> None:
        """The running arc of object ``i`` ends at ``end`` [s] (for backends that learn the
        end only when it comes)."""
        self.end[i] = end
        self._ends[i] = end
        ex = self.history[self._hist[i]]
        self.history[self._hist[i]] = Executed(ex.action, i, ex.start, end)
        self._next = None

    def abort(self, i: int) -> None:
        """The running arc of object ``i`` failed: the object is back in its source state,
        the taker is free again, the arc leaves the history."""
        tb = self.tb
        k = self.running[i]
        self.moving[i] = False
        self.running[i] = -1
        self.end[i] = 0.0
        self._ends.pop(i, None)
        h0 = self._hist.pop(i)
        del self.history[h0]
        self._hist = {j: h - (h > h0) for j, h in self._hist.items()}
        if tb.act_transition[k]:
            e = int(tb.act_tgt_ee[k])
            self.count[e] -= 1
            if self.tracks[e] and self.count[e] == 0:
                self._set_arrivals(e)
        self.startable[self.state[i]] = True
        self._next = None

    def advance(self, until: float) -> int:
        """Move the clock to ``until`` [s], ending every arc due by then; return how many
        objects it delivered."""
        self.t = until
        self._next = None
        if self._releases:
            self._release_due()
        done = [i for i, end in self._ends.items() if end <= until + TIME_TOL]
        if not done:
            return 0
        tb = self.tb
        b = self.bound
        assert b is not None
        delivered = 0
        for i in sorted(done):
            k = self.running[i]
            del self._ends[i]
            del self._hist[i]
            self.moving[i] = False
            self.running[i] = -1
            self.end[i] = 0.0
            self.state[i] = tb.act_tgt[k]
            self.n_steps[i] += 1
            if tb.act_transition[k]:
                e = int(tb.act_src_ee[k])
                self.count[e] -= 1
                self.free_at[e] = until
                self.free_ws[e] = tb.act_ws[k]
                self.arrive[e] = until + b.travel[e, tb.act_ws[k]]
                if self.tracks[e] and self.count[e] == 0:
                    self._set_arrivals(e)
                if self.draws_back[e] and not self.draws_back[tb.act_tgt_ee[k]]:
                    self._after_put_down(e, int(tb.act_ws[k]), until)
            if self.state[i] == b.goal[i]:
                self.delivered[i] = True
                delivered += 1
            else:
                self.startable[self.state[i]] = True
        if self.makespan is None and self.delivered.all():
            self.makespan = until
        return delivered

    def _after_put_down(self, giver: int, w: int, t: float) -> None:
        """Arm ``giver`` put an object down in workspace ``w`` at ``t`` [s]: the other free
        arms that draw back arrive there no earlier than ``t`` plus their travel (the planner's
        rule, :func:`~mhandling.planning.search.put_down_by_other`)."""
        b = self.bound
        assert b is not None
        for j in np.flatnonzero(self.draws_back & (self.count == 0) & self.tracks):
            if j == giver:
                continue
            later = t + b.travel[j, self.free_ws[j], w]
            if later > self.arrive[j, w]:
                self.arrive[j, w] = later
                self._set_arrivals(int(j))

    # ---------------------------------------------------------------- reports

    def timeline(self) -> dict[str, list[tuple[str, float, float]]]:
        """Per end-effector, ``(object, start, end)`` of every hold so far [s] (``inf``: still
        held), in the sense of rule V2."""
        tb = self.tb
        out: dict[str, list[tuple[str, float, float]]] = {e: [] for e in tb.en.end_effectors}
        start = dict.fromkeys(range(tb.n_obj), 0.0)
        for ex in self.history:
            k = ex.action
            if not tb.act_transition[k]:
                continue
            src = tb.en.end_effectors[tb.act_src_ee[k]]
            out[src].append((tb.en.objects[ex.obj], start[ex.obj], ex.end))
            start[ex.obj] = ex.start
        for i in range(tb.n_obj):
            e = tb.state_ee[self.state[i]]
            k = self.running[i]
            if k >= 0 and tb.act_transition[k]:
                e = tb.act_tgt_ee[k]
            out[tb.en.end_effectors[e]].append((tb.en.objects[i], start[i], math.inf))
        for holds in out.values():
            holds.sort(key=lambda h: (h[1], h[0]))
        return out
