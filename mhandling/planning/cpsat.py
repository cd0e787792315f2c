"""An exact reference planner (``--planner cpsat``): the whole queue as one OR-Tools CP-SAT model.

Per object an arc flow over its graph and one optional hold per end-effector it visits; per
end-effector ``NoOverlap`` or ``Cumulative``; rule V3 with order Booleans. Times are integer
milliseconds (:data:`SCALE`), rounded up. :func:`plan_cpsat` starts from the best ``sipp`` or
``paper`` plan (:func:`default_incumbent`) and never returns a longer one. See
docs/planners.md#cp-sat.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from ortools.sat.python import cp_model

from mhandling.options import TIME_TOL
from mhandling.planning.bounds import lower_bound, time_on
from mhandling.planning.domain import Arc, Domain, ObjectSpec, State
from mhandling.planning.graph import object_graph
from mhandling.planning.order import check_limits, plan_ordered
from mhandling.plans.commands import merge_commands
from mhandling.plans.plan import ObjectPlan, Plan, Status, Step
from mhandling.plans.validate import check_plan, checking

SCALE = 1000  #: model time units per second (milliseconds)
BEST_MAX_INCUMBENT = 7  #: most objects for which the incumbent comes from every queue order


@dataclass
class CpsatInfo:
    """What the solver did: status, times [s], objective and bound [s]."""

    status: str = ""
    seconds: float = 0.0
    makespan: float = math.nan
    bound: float = 0.0
    exact: bool = True  #: no duration was rounded and the home rule was implied
    used_incumbent: bool = False
    notes: list[str] = field(default_factory=list)


def _ticks(t: float) -> int:
    """Seconds to model units, rounded up (a tolerance of 1 ns keeps 1.2 at 1200)."""
    return math.ceil(t * SCALE - 1e-6)


def _rounded(t: float) -> bool:
    """Whether ``t`` [s] is not a whole number of model units."""
    return abs(_ticks(t) / SCALE - t) > 1e-9


@dataclass
class _Hold:
    """One possible hold of an end-effector by an object in the model."""

    obj: int
    interval: cp_model.IntervalVar
    start: cp_model.LinearExprT
    end: cp_model.LinearExprT
    present: cp_model.LinearExprT  # literal, or 1
    take: dict[str, cp_model.LinearExprT]  # workspace -> literal (empty: held from time 0)
    release: dict[str, cp_model.LinearExprT]  # workspace -> literal (empty: never released)
    initial: bool


def plan_cpsat(
    domain: Domain,
    *,
    time_limit: float = 30.0,
    workers: int = 2,
    incumbent: Plan | None = None,
    info: CpsatInfo | None = None,
    check: bool | None = None,
) -> Plan:
    """Plan ``domain`` with the CP-SAT model (see docs/planners.md#cp-sat).

    Args:
        domain: The factory and its queue.
        time_limit: Solver wall time [s].
        workers: CP-SAT search workers.
        incumbent: A valid plan to start from and to return if CP-SAT does not beat it
            (default: :func:`default_incumbent`).
        info: Filled with the solver's status, bound and times when given.
        check: Whether to validate the plan before returning it (default: the environment
            variable ``MHANDLING_CHECK_PLANS``, :func:`mhandling.plans.validate.checking`).

    The plan's ``extra`` holds ``cpsat_status``, ``optimal`` and ``cpsat_bound`` [s].

    Raises:
        InvalidPlanError: When checking, for an invalid plan (a bug of the model).
    """
    check_limits(time_limit, workers)
    info = info if info is not None else CpsatInfo()
    t0 = time.perf_counter()
    if incumbent is None:
        incumbent = default_incumbent(domain, min(1.0, time_limit / 4))
    model = _Model(domain, incumbent, info)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = max(0.05, time_limit - (time.perf_counter() - t0))
    solver.parameters.num_workers = workers
    solver.parameters.random_seed = 0
    status = solver.solve(model.model)
    info.status = solver.status_name(status)
    info.seconds = time.perf_counter() - t0
    plan = None
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        info.bound = solver.best_objective_bound / SCALE
        plan = model.extract(solver)
        info.makespan = plan.makespan
    if plan is None or (len(plan.skipped), plan.makespan - TIME_TOL) > (
        len(incumbent.skipped),
        incumbent.makespan,
    ):
        info.used_incumbent = True
        info.notes.append("CP-SAT found nothing better: the incumbent plan is returned")
        plan = Plan(domain.scenario, "cpsat", incumbent.objects, incumbent.commands)
    optimal = status == cp_model.OPTIMAL and info.exact and not info.used_incumbent
    plan.extra.update(
        {
            "cpsat_status": info.status,
            "optimal": optimal,
            "exact": info.exact,
            "cpsat_bound": round(info.bound, 6),
        }
    )
    return check_plan(plan, domain) if checking(check) else plan


def default_incumbent(domain: Domain, time_limit: float) -> Plan:
    """The best plan of ``sipp`` with order search (``time_limit`` [s]) and, for at most
    :data:`BEST_MAX_INCUMBENT` objects, of ``sipp`` and ``paper`` over every queue order."""
    plans = [plan_ordered(domain, "sipp", "search", time_limit=time_limit)]
    if len(domain.objects) <= BEST_MAX_INCUMBENT:
        plans += [plan_ordered(domain, p, "best") for p in ("sipp", "paper")]
    return min(plans, key=lambda p: (len(p.skipped), p.makespan))


class _Model:
    def __init__(self, domain: Domain, incumbent: Plan | None, info: CpsatInfo) -> None:
        self.domain = domain
        self.info = info
        m = self.model = cp_model.CpModel()
        ees = {e.name: e for e in domain.end_effectors}
        for o in domain.objects:
            if o.initial != o.goal and any(_rounded(a.duration) for a in o.arcs):
                info.exact = False
                break
        for eff in domain.end_effectors:
            if any(_rounded(t) for t in eff.travel.values()):
                info.exact = False
        # the horizon: the incumbent's makespan (rounded up, with slack) bounds the optimum
        if incumbent is not None and not incumbent.skipped:
            steps = sum(len(op.steps) for op in incumbent.objects)
            horizon = _ticks(incumbent.makespan) + steps + 1
        else:
            horizon = _ticks(
                max((o.release for o in domain.objects), default=0.0)
                + sum(sum(a.duration for a in o.arcs) for o in domain.objects)
            )
            horizon += _ticks(sum(max(e.travel.values(), default=0.0) for e in ees.values()))
        self.horizon = horizon
        end_of_time = horizon + 1
        self.makespan = m.new_int_var(0, horizon, "makespan")
        twins: dict[tuple[int, State, State], list[tuple[int, int, cp_model.IntVar]]] = {}
        holds: dict[str, list[_Hold]] = {e: [] for e in ees}
        self.paths: list[
            tuple[ObjectSpec, dict[Arc, tuple[cp_model.IntVar, cp_model.IntVar]] | None]
        ]
        self.paths = []
        hint = {op.name: op for op in incumbent.objects} if incumbent is not None else {}
        for k, obj in enumerate(domain.objects):
            if obj.initial == obj.goal:
                iv = m.new_fixed_size_interval_var(0, end_of_time, f"o{k}_still")
                holds[obj.initial.ee].append(_Hold(k, iv, 0, end_of_time, 1, {}, {}, True))
                self.paths.append((obj, {}))
                continue
            arcs = _useful_arcs(obj)
            if not arcs:  # skipped, as the other planners do: it stays where it is
                iv = m.new_fixed_size_interval_var(0, end_of_time, f"o{k}_stuck")
                holds[obj.initial.ee].append(_Hold(k, iv, 0, end_of_time, 1, {}, {}, True))
                self.paths.append((obj, None))
                continue
            rel = _ticks(obj.release)
            fwd, back = _distances(obj, arcs)
            var: dict[Arc, tuple[cp_model.IntVar, cp_model.IntVar]] = {}
            for j, a in enumerate(arcs):
                lo = rel + fwd[a.source]
                hi = horizon - back[a.target] - _ticks(a.duration)
                u = m.new_bool_var(f"o{k}_u{j}")
                if hi < lo:  # no path through this arc within the horizon
                    m.add(u == 0)
                    hi = lo
                var[a] = (u, m.new_int_var(lo, hi, f"o{k}_s{j}"))
            m.add(self.makespan >= rel + back[obj.initial])
            self.paths.append((obj, var))
            states = {a.source for a in arcs} | {a.target for a in arcs}
            arrive = {
                st: m.new_int_var(
                    0 if st == obj.initial else min(horizon, rel + fwd[st]),
                    max(0, horizon - back[st]),
                    f"o{k}_t{st}",
                )
                for st in states
            }
            m.add(arrive[obj.initial] == 0)
            ins: dict[State, list[Arc]] = {st: [] for st in states}
            outs: dict[State, list[Arc]] = {st: [] for st in states}
            for a in arcs:
                ins[a.target].append(a)
                outs[a.source].append(a)
            for st in states:
                n_in = sum(var[a][0] for a in ins[st])
                n_out = sum(var[a][0] for a in outs[st])
                if st == obj.initial:
                    m.add(n_out == 1)
                    m.add(n_in == 0)
                elif st == obj.goal:
                    m.add(n_in == 1)
                    m.add(n_out == 0)
                else:
                    m.add(n_in == n_out)
                    m.add(n_in <= 1)
            for a in arcs:
                used, start = var[a]
                m.add(start >= arrive[a.source]).only_enforce_if(used)
                m.add(arrive[a.target] == start + _ticks(a.duration)).only_enforce_if(used)
            m.add(self.makespan >= arrive[obj.goal])
            first = m.new_int_var(rel, horizon, f"o{k}_first")
            for a in outs[obj.initial]:
                m.add(first == var[a][1]).only_enforce_if(var[a][0])
            twins.setdefault((id(obj.arcs), obj.initial, obj.goal), []).append((rel, k, first))
            self._holds_of(k, obj, arcs, var, holds, end_of_time, rel)
            op = hint.get(obj.name)
            if op is not None and op.status is Status.PLANNED:
                used_keys = {s.key: s.start for s in op.steps}
                for a, (u, s) in var.items():
                    m.add_hint(u, a.key in used_keys)
                    if a.key in used_keys:
                        m.add_hint(s, round(used_keys[a.key] * SCALE))
        for group in twins.values():  # identical objects leave in release order (symmetry:
            group.sort(key=lambda x: (x[0], x[1]))  # swapping their plans keeps every rule)
            for (_, _, first_a), (_, _, first_b) in itertools.pairwise(group):
                m.add(first_a <= first_b)
        for e, mine in holds.items():
            if not mine:
                continue
            ee = ees[e]
            if ee.capacity == 1:
                m.add_no_overlap([h.interval for h in mine])
            else:
                m.add_cumulative([h.interval for h in mine], [1] * len(mine), ee.capacity)
            if ee.movable and ee.capacity == 1:
                self._travel(e, mine)
        m.add(self.makespan >= math.floor(lower_bound(domain).value * SCALE + 1e-6))
        m.minimize(self.makespan)

    def _holds_of(
        self,
        k: int,
        obj: ObjectSpec,
        arcs: Sequence[Arc],
        var: dict[Arc, tuple[cp_model.IntVar, cp_model.IntVar]],
        holds: dict[str, list[_Hold]],
        end_of_time: int,
        rel: int,
    ) -> None:
        m = self.model
        g = object_graph(obj)
        for e in sorted({a.source.ee for a in arcs} | {a.target.ee for a in arcs}):
            # the least time the object spends with e: a lower bound on the size of its hold
            least = max(0, math.floor(time_on(g, obj.initial, obj.goal, e) * SCALE + 1e-6))
            entries = [a for a in arcs if a.target.ee == e and a.source.ee != e]
            exits = [a for a in arcs if a.source.ee == e and a.target.ee != e]
            n_in = sum(var[a][0] for a in entries)
            n_out = sum(var[a][0] for a in exits)
            tag = f"o{k}_{e}"
            take = _by_workspace(m, entries, var, f"{tag}_take")
            release = _by_workspace(m, exits, var, f"{tag}_rel")
            first, last = e == obj.initial.ee, e == obj.goal.ee
            if first:  # held from time 0 until the exit, if there is one
                m.add(n_in == (n_out if last else 0))
                m.add(n_out <= 1)
                end = m.new_int_var(0 if last else rel + least, end_of_time, f"{tag}_end0")
                for a in exits:
                    u, s = var[a]
                    m.add(end == s + _ticks(a.duration)).only_enforce_if(u)
                if exits and last:
                    left = m.new_bool_var(f"{tag}_left")
                    m.add(n_out == left)
                    m.add(end == end_of_time).only_enforce_if(~left)
                elif not exits:
                    m.add(end == end_of_time)
                iv = m.new_interval_var(0, end, end, f"{tag}_hold0")
                holds[e].append(_Hold(k, iv, 0, end, 1, {}, release, True))
                if not last:
                    continue
            if last:  # from the entry to the end of time
                if not first:
                    m.add(n_out == 0)
                    m.add(n_in == 1)
                if not entries:
                    continue
                present = m.new_bool_var(f"{tag}_goal")
                m.add(n_in == present)
                start = m.new_int_var(0, end_of_time, f"{tag}_start9")
                for a in entries:
                    u, s = var[a]
                    m.add(start == s).only_enforce_if(u)
                size = m.new_int_var(0, end_of_time, f"{tag}_size9")
                iv = m.new_optional_interval_var(start, size, end_of_time, present, f"{tag}_hold9")
                holds[e].append(_Hold(k, iv, start, end_of_time, present, take, {}, False))
                continue
            if not entries:
                continue
            present = m.new_bool_var(f"{tag}_visit")
            m.add(n_in == present)
            m.add(n_out == present)
            start = m.new_int_var(0, end_of_time, f"{tag}_start")
            end = m.new_int_var(0, end_of_time, f"{tag}_end")
            for a in entries:
                u, s = var[a]
                m.add(start == s).only_enforce_if(u)
            for a in exits:
                u, s = var[a]
                m.add(end == s + _ticks(a.duration)).only_enforce_if(u)
            size = m.new_int_var(min(least, end_of_time), end_of_time, f"{tag}_size")
            iv = m.new_optional_interval_var(start, size, end, present, f"{tag}_hold")
            holds[e].append(_Hold(k, iv, start, end, present, take, release, False))

    def _travel(self, e: str, mine: list[_Hold]) -> None:
        """Rule V3 between every two holds of one movable end-effector of capacity one."""
        m = self.model
        ee = self.domain.ee(e)
        big = self.horizon + 2

        def travel(a: str, b: str) -> int:
            t = self.domain.travel_time(e, a, b)
            return big if t == math.inf else _ticks(t)

        starts_here = any(h.initial for h in mine)
        if ee.home is not None and not starts_here:
            for h in mine:
                for w, lit in h.take.items():
                    m.add(h.start >= travel(ee.home, w)).only_enforce_if(_lits(lit, h.present))
            self._check_home_implied(e)
        for i, h1 in enumerate(mine):
            for h2 in mine[i + 1 :]:
                if h1.obj == h2.obj:
                    continue  # one object: its holds of e are in path order (see _holds_of)
                if h1.initial or h2.initial:  # the one held from time 0 comes first
                    a, b = (h1, h2) if h1.initial else (h2, h1)
                    self._after(a, b, travel, [])
                    continue
                order = m.new_bool_var(f"{e}_o{h1.obj}_o{h2.obj}")
                self._after(h1, h2, travel, [order])
                self._after(h2, h1, travel, [~order])
        for h in mine:  # an object that starts and ends on e: back after its own release
            same = [g for g in mine if g.obj == h.obj and g is not h]
            if h.initial and same:
                self._after(h, same[0], travel, [])

    def _after(
        self,
        a: _Hold,
        b: _Hold,
        travel: object,
        cond: list[cp_model.LinearExprT],
    ) -> None:
        """``b`` starts after ``a`` ends plus the travel between them (when both are used)."""
        m = self.model
        fn = travel  # (str, str) -> int
        base = [*cond, *_lits(a.present), *_lits(b.present)]
        if not a.release or not b.take:  # a never released (b cannot follow), b held from 0
            m.add(b.start >= a.end).only_enforce_if(base)
            return
        for wa, la in a.release.items():
            for wb, lb in b.take.items():
                gap = fn(wa, wb)  # type: ignore[operator]
                m.add(b.start >= a.end + gap).only_enforce_if([*base, la, lb])

    def _check_home_implied(self, e: str) -> None:
        """The home rule is applied to every hold; that is exact when loaded moves of ``e`` are
        no faster than its empty travel (then a later hold is farther from time 0 anyway)."""
        for o in self.domain.objects:
            for a in o.arcs:
                if a.source.ee == e and a.target.ee == e:
                    t = self.domain.travel_time(e, a.source.workspace, a.target.workspace)
                    if a.duration < t - TIME_TOL:
                        self.info.exact = False
                        return

    def extract(self, solver: cp_model.CpSolver) -> Plan:
        objects = []
        for obj, var in self.paths:
            if var is None:
                why = "the goal cannot be reached from the initial state in the object's graph"
                objects.append(ObjectPlan(obj.name, Status.SKIPPED, (), why))
                continue
            if obj.initial == obj.goal:
                objects.append(ObjectPlan(obj.name, Status.PLANNED, ()))
                continue
            nxt = {a.source: a for a, (u, _) in var.items() if solver.boolean_value(u)}
            steps = []
            st = obj.initial
            while st != obj.goal:
                a = nxt[st]
                steps.append(Step.of(a, solver.value(var[a][1]) / SCALE))
                st = a.target
            objects.append(ObjectPlan(obj.name, Status.PLANNED, tuple(steps)))
        objs = tuple(objects)
        return Plan(self.domain.scenario, "cpsat", objs, merge_commands(self.domain, objs))


def _lits(*xs: cp_model.LinearExprT) -> list[cp_model.LinearExprT]:
    return [x for x in xs if not isinstance(x, int)]


def _by_workspace(
    m: cp_model.CpModel,
    arcs: Sequence[Arc],
    var: dict[Arc, tuple[cp_model.IntVar, cp_model.IntVar]],
    tag: str,
) -> dict[str, cp_model.LinearExprT]:
    """Per workspace, a literal: one of ``arcs`` there is used (at most one is)."""
    out: dict[str, cp_model.LinearExprT] = {}
    for w in sorted({a.source.workspace for a in arcs}):
        here = [var[a][0] for a in arcs if a.source.workspace == w]
        if len(here) == 1:
            out[w] = here[0]
        else:
            lit = m.new_bool_var(f"{tag}_{w}")
            m.add(sum(here) == lit)
            out[w] = lit
    return out


def _distances(obj: ObjectSpec, arcs: Sequence[Arc]) -> tuple[dict[State, int], dict[State, int]]:
    """Shortest durations [model units] from the initial state and to the goal, per state."""

    def dijkstra(start: State, forward: bool) -> dict[State, int]:
        nbrs: dict[State, list[tuple[State, int]]] = {}
        for a in arcs:
            u, v = (a.source, a.target) if forward else (a.target, a.source)
            nbrs.setdefault(u, []).append((v, _ticks(a.duration)))
        dist = {start: 0}
        heap = [(0, start)]
        while heap:
            d, u = heapq.heappop(heap)
            if d > dist[u]:
                continue
            for v, w in nbrs.get(u, ()):
                if d + w < dist.get(v, 1 << 60):
                    dist[v] = d + w
                    heapq.heappush(heap, (d + w, v))
        return dist

    return dijkstra(obj.initial, True), dijkstra(obj.goal, False)


def _useful_arcs(obj: ObjectSpec) -> list[Arc]:
    """Arcs on some path from the initial state to the goal (forward and backward reachable)."""
    succ: dict[State, list[Arc]] = {}
    pred: dict[State, list[Arc]] = {}
    for a in obj.arcs:
        succ.setdefault(a.source, []).append(a)
        pred.setdefault(a.target, []).append(a)

    def reach(start: State, nbrs: dict[State, list[Arc]], forward: bool) -> set[State]:
        seen = {start}
        stack = [start]
        while stack:
            s = stack.pop()
            for a in nbrs.get(s, ()):
                t = a.target if forward else a.source
                if t not in seen:
                    seen.add(t)
                    stack.append(t)
        return seen

    fwd = reach(obj.initial, succ, True)
    back = reach(obj.goal, pred, False)
    keep = fwd & back
    return [
        a
        for a in obj.arcs
        if a.source in keep
        and a.target in keep
        and a.target != obj.initial
        and a.source != obj.goal
    ]
