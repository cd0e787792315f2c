"""Queue orders for the time-varying planners: ``fifo``, ``best`` and ``search``.

:func:`plan_ordered` plans with ``sipp`` or ``paper`` in the order that :func:`order_search`
chooses: the queue as given, every order (branch and bound, at most :data:`BEST_MAX`
objects), or priority rules and local search from FIFO, never worse than FIFO. Every order
keeps the release times. See docs/planners.md#queue-orders.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import itertools
import math
import random
import time
from collections.abc import Sequence
from dataclasses import dataclass

from mhandling.errors import PlanningError
from mhandling.options import TIME_TOL, Backend, Order
from mhandling.planning.bounds import lower_bound
from mhandling.planning.domain import Arc, Domain, ObjectSpec
from mhandling.planning.planner import Checker, QueuePlanner
from mhandling.plans.plan import Plan

BEST_MAX = 9  #: most objects for which ``best`` tries every order

#: (skipped objects, makespan [s], sum of delivery times [s]): smaller is better.
Key = tuple[int, float, float]


@dataclass(frozen=True)
class OrderStats:
    """What an order search did."""

    order: tuple[str, ...]  #: object names in planning order
    genes: tuple[Gene, ...]  #: the same with each object's hold-back and avoided end-effector
    key: Key
    evaluated: int  #: orders planned (whole or from a shared prefix)
    seconds: float


#: One entry of a planning order: (object index, hold-back [s], what it avoids: end-effectors,
#: or hand-overs ``"a>b"`` from end-effector ``a`` to ``b``).
Gene = tuple[int, float, tuple[str, ...]]


class _Orders:
    """Plans orders of genes, replanning only past their common prefix."""

    def __init__(
        self,
        domain: Domain,
        planner: str,
        timing: str,
        checker: Checker | None,
        check: bool | None = None,
    ) -> None:
        self.domain = domain
        self.queue = QueuePlanner(domain, planner, timing=timing, checker=checker, check=check)
        self.pushed: list[Gene] = []
        self.evaluated = 0
        self._variants: dict[Gene, ObjectSpec] = {}
        self._arcs: dict[tuple[int, tuple[str, ...]], tuple[Arc, ...]] = {}

    def object(self, gene: Gene) -> ObjectSpec:
        """The object of ``gene``: released later by its hold-back, without the arcs of the
        end-effector it avoids (one arcs tuple per avoided end-effector and object type, so
        that the planner's search graphs are shared)."""
        i, delay, avoid = gene
        obj = self.domain.objects[i]
        if not delay and not avoid:
            return obj
        found = self._variants.get(gene)
        if found is None:
            arcs = obj.arcs
            if avoid:
                key = (id(obj.arcs), avoid)
                if key not in self._arcs:
                    self._arcs[key] = tuple(
                        a for a in obj.arcs if not any(_avoids(x, a) for x in avoid)
                    )
                arcs = self._arcs[key]
            found = dataclasses.replace(obj, release=obj.release + delay, arcs=arcs)
            self._variants[gene] = found
        return found

    def set_prefix(self, prefix: Sequence[Gene]) -> None:
        k = 0
        while k < len(self.pushed) and k < len(prefix) and self.pushed[k] == prefix[k]:
            k += 1
        while len(self.pushed) > k:
            self.queue.pop()
            self.pushed.pop()
        for gene in prefix[k:]:
            self.queue.push(self.object(gene))
            self.pushed.append(gene)

    def key(self) -> Key:
        skipped = 0
        makespan = total = 0.0
        for pushed in self.queue.stack:
            t = pushed.plan.delivered_at
            if t is None:
                skipped += 1
            else:
                makespan = max(makespan, t)
                total += t
        return (skipped, makespan, total)

    def evaluate(self, order: Sequence[Gene]) -> Key:
        self.set_prefix(order)
        self.evaluated += 1
        return self.key()

    def holders(self, position: int) -> list[str]:
        """What the object planned at ``position`` could avoid: the end-effectors it passes
        through (neither its initial nor its goal holder) and its hand-overs (``"a>b"``)."""
        pushed = self.queue.stack[position]
        obj, op = pushed.obj, pushed.plan
        ees = {s.target.ee for s in op.steps} - {obj.initial.ee, obj.goal.ee}
        pairs = {f"{s.source.ee}>{s.target.ee}" for s in op.steps if s.is_transition}
        return sorted(ees | pairs)


def _avoids(avoid: str, arc: Arc) -> bool:
    """Whether ``arc`` touches end-effector ``avoid``, or is the hand-over ``"a>b"``."""
    if ">" in avoid:
        return f"{arc.source.ee}>{arc.target.ee}" == avoid
    return avoid in (arc.source.ee, arc.target.ee)


def _fifo(n: int) -> list[Gene]:
    return [(i, 0.0, ()) for i in range(n)]


def better(a: Key, b: Key) -> bool:
    """Whether ``a`` is strictly better than ``b`` (times compared to 1 µs)."""
    if a[0] != b[0]:
        return a[0] < b[0]
    if abs(a[1] - b[1]) > TIME_TOL:
        return a[1] < b[1]
    return a[2] < b[2] - TIME_TOL


@dataclass(frozen=True)
class SearchOptions:
    """How to plan and search (see :func:`plan_ordered` for each field)."""

    timing: str = "late"
    checker: Checker | None = None
    time_limit: float = 1.0  #: [s]
    seed: int = 0
    workers: int = 1
    backend: str = "processes"


def plan_ordered(
    domain: Domain,
    planner: str = "sipp",
    order: str = "fifo",
    *,
    timing: str = "late",
    checker: Checker | None = None,
    time_limit: float = 1.0,
    seed: int = 0,
    workers: int = 1,
    backend: str = "processes",
    check: bool | None = None,
) -> Plan:
    """Plan ``domain`` with ``planner`` in the queue order chosen by ``order``.

    Args:
        domain: The factory and its queue.
        planner: ``sipp`` or ``paper``.
        order: ``fifo``, ``best`` or ``search`` (see docs/planners.md#queue-orders).
        timing: As for :func:`mhandling.planning.planner.plan_domain`.
        checker: As for :func:`mhandling.planning.planner.plan_domain` (one process only).
        time_limit: Wall time [s] of ``search`` (each worker's).
        seed: Seed of the random moves of ``search``.
        workers: Independent searches run in parallel (``search`` only).
        backend: ``processes`` or ``ray`` for ``workers > 1``.
        check: As for :func:`mhandling.planning.planner.plan_domain`.

    The plan's ``extra`` holds ``order`` (the option) and ``queue`` (the planning order).

    Raises:
        PlanningError: For an unknown option, ``best`` on more than :data:`BEST_MAX` objects,
            or ``backend="ray"`` without Ray installed.
        InvalidPlanError: When checking, for an invalid plan (a bug of the planner).
    """
    options = SearchOptions(timing, checker, time_limit, seed, workers, backend)
    result = order_search(domain, planner, order, options)
    orders = _Orders(domain, planner, timing, checker, check)
    orders.set_prefix(result.genes)
    plan = orders.queue.plan()
    plan.extra.update({"order": order, "queue": list(result.order)})
    held = {domain.objects[i].name: d for i, d, _ in result.genes if d}
    avoided = {domain.objects[i].name: list(e) for i, _, e in result.genes if e}
    if held:
        plan.extra["held_back"] = held
    if avoided:
        plan.extra["avoided"] = avoided
    return plan


def order_search(
    domain: Domain,
    planner: str = "sipp",
    order: str = "search",
    options: SearchOptions | None = None,
) -> OrderStats:
    """The planning order that :func:`plan_ordered` uses, with what finding it cost."""
    opts = options if options is not None else SearchOptions()
    timing, checker, time_limit = opts.timing, opts.checker, opts.time_limit
    seed, workers, backend = opts.seed, opts.workers, opts.backend
    order = Order.parse(order, PlanningError)
    backend = Backend.parse(backend, PlanningError)
    check_limits(time_limit, workers)
    n = len(domain.objects)
    if order == "best" and n > BEST_MAX:
        raise PlanningError(
            f"order 'best' tries every order of at most {BEST_MAX} objects; this queue has {n} "
            "(use --order search)"
        )
    t0 = time.perf_counter()
    if order == "fifo" or n < 2:
        orders = _Orders(domain, planner, timing, checker)
        key = orders.evaluate(_fifo(n))
        return _stats(domain, _fifo(n), key, orders.evaluated, t0)
    if order == "best":
        return _best(domain, planner, timing, checker, t0)
    if workers == 1:
        best, key, evaluated = _search(domain, planner, timing, checker, time_limit, seed)
        return _stats(domain, best, key, evaluated, t0)
    if checker is not None:
        raise PlanningError("order search over several workers cannot share a checker")
    runs = _parallel(domain, planner, timing, time_limit, seed, workers, backend)
    best, key, _ = runs[0]
    for b, k, _ in runs[1:]:  # worker 0 starts from FIFO like the others: its key is an upper
        if better(k, key):  # bound on fifo's, so keeping the strictly better ones is safe
            best, key = b, k
    return _stats(domain, best, key, sum(r[2] for r in runs), t0)


def check_limits(time_limit: float, workers: int) -> None:
    """Refuse a time limit [s] that is not a positive number and fewer than one worker."""
    if not (time_limit > 0 and math.isfinite(time_limit)):
        raise PlanningError(
            f"the time limit must be a positive number of seconds, got {time_limit}"
        )
    if workers < 1:
        raise PlanningError(f"workers must be at least 1, got {workers}")


def _stats(
    domain: Domain, order: Sequence[Gene], key: Key, evaluated: int, t0: float
) -> OrderStats:
    names = tuple(domain.objects[g[0]].name for g in order)
    return OrderStats(names, tuple(order), key, evaluated, time.perf_counter() - t0)


def _best(
    domain: Domain, planner: str, timing: str, checker: Checker | None, t0: float
) -> OrderStats:
    orders = _Orders(domain, planner, timing, checker)
    n = len(domain.objects)
    earliest = [b.earliest for b in lower_bound(domain).objects]
    best_order = _fifo(n)
    best_key = orders.evaluate(best_order)

    def dfs(prefix: list[Gene], rest: list[int]) -> None:
        nonlocal best_order, best_key
        orders.set_prefix(prefix)
        key = orders.key()
        if not rest:
            orders.evaluated += 1
            if better(key, best_key):
                best_order, best_key = list(prefix), key
            return
        bound = max([key[1]] + [earliest[i] for i in rest])
        if key[0] > best_key[0] or (key[0] == best_key[0] and bound >= best_key[1] - TIME_TOL):
            return  # nothing below can be strictly better
        for i in rest:
            dfs([*prefix, (i, 0.0, ())], [j for j in rest if j != i])

    dfs([], list(range(n)))
    return _stats(domain, best_order, best_key, orders.evaluated, t0)


def _rules(domain: Domain) -> list[list[Gene]]:
    """Orders from priority rules on the objects' lower bounds (see
    docs/planners.md#queue-orders)."""
    bounds = lower_bound(domain).objects
    n = len(domain.objects)
    release = [o.release for o in domain.objects]
    earliest = [b.earliest for b in bounds]
    path = [b.earliest - o.release for b, o in zip(bounds, domain.objects, strict=True)]
    head = [max((r for _, r, _, _ in b.through), default=b.earliest) for b in bounds]
    idx = range(n)
    rules = [
        sorted(idx, key=lambda i: (earliest[i], i)),
        sorted(idx, key=lambda i: (release[i], -path[i], i)),
        sorted(idx, key=lambda i: (-path[i], release[i], i)),
        sorted(idx, key=lambda i: (head[i], i)),
    ]
    return [[(i, 0.0, ()) for i in rule] for rule in rules]


def _search(
    domain: Domain,
    planner: str,
    timing: str,
    checker: Checker | None,
    time_limit: float,
    seed: int,
) -> tuple[list[Gene], Key, int]:
    """Iterated local search over orders from FIFO and the priority rules."""
    deadline = time.perf_counter() + time_limit
    rng = random.Random(f"mhandling.planning.order/{seed}")
    orders = _Orders(domain, planner, timing, checker)
    n = len(domain.objects)
    floor = lower_bound(domain).value + TIME_TOL  # no order can beat it: stop there
    best = _fifo(n)
    best_key = orders.evaluate(best)  # the FIFO incumbent
    for cand in _rules(domain):
        if time.perf_counter() > deadline or best_key[1] <= floor:
            break
        key = orders.evaluate(cand)
        if better(key, best_key):
            best, best_key = cand, key
    current, current_key = list(best), best_key
    while time.perf_counter() < deadline and not (best_key[0] == 0 and best_key[1] <= floor):
        current, current_key = _descend(orders, current, current_key, rng, deadline)
        if better(current_key, best_key):
            best, best_key = list(current), current_key
        # restart from the best order, shaken by two random moves
        current = list(best)
        for _ in range(2):
            i, j = rng.randrange(n), rng.randrange(n)
            current.insert(j, current.pop(i))
        current_key = orders.evaluate(current)
    return best, best_key, orders.evaluated


HOLD_BACKS = (0.0, 0.5, 1.0, 2.0, 4.0)  #: hold-backs [s] that local search tries


def _moves(orders: _Orders, order: list[Gene], rng: random.Random) -> list[list[Gene]]:
    """Neighbours of ``order``: one object moved to another place; one object held back (its
    release later by one of :data:`HOLD_BACKS`); one object kept away from one end-effector of
    its current path, or allowed back. All of them for short queues, a random sample else."""
    n = len(order)
    orders.set_prefix(order)
    out = []

    def moved(i: int, j: int) -> list[Gene]:
        cand = list(order)
        cand.insert(j, cand.pop(i))
        return cand

    def changed(p: int, delay: float, avoid: tuple[str, ...]) -> list[Gene]:
        cand = list(order)
        cand[p] = (order[p][0], delay, avoid)
        return cand

    if n <= 12:
        out += [moved(i, j) for i, j in itertools.product(range(n), range(n)) if i != j]
        for p, (_, delay, avoid) in enumerate(order):
            out += [changed(p, d, avoid) for d in HOLD_BACKS if d != delay]
            out += [
                changed(p, delay, tuple(sorted({*avoid, e})))
                for e in orders.holders(p)
                if e not in avoid
            ]
            out += [changed(p, delay, tuple(x for x in avoid if x != e)) for e in avoid]
        rng.shuffle(out)
        return out
    for _ in range(4 * n):
        p = rng.randrange(n)
        kind = rng.random()
        if kind < 0.6:
            out.append(moved(p, rng.randrange(n)))
        elif kind < 0.8:
            out.append(changed(p, rng.choice(HOLD_BACKS), order[p][2]))
        else:
            ees = orders.holders(p)
            if ees and rng.random() < 0.7:
                out.append(changed(p, order[p][1], tuple(sorted({*order[p][2], rng.choice(ees)}))))
            else:
                out.append(changed(p, order[p][1], ()))
    return out


def _descend(
    orders: _Orders, order: list[Gene], key: Key, rng: random.Random, deadline: float
) -> tuple[list[Gene], Key]:
    """First-improvement descent over :func:`_moves`."""
    improved = True
    while improved and time.perf_counter() < deadline:
        improved = False
        for cand in _moves(orders, order, rng):
            if time.perf_counter() > deadline:
                break
            if cand == order:
                continue
            k = orders.evaluate(cand)
            if better(k, key):
                order, key, improved = cand, k, True
                break
    return order, key


def _worker(
    domain: Domain, planner: str, timing: str, time_limit: float, seed: int
) -> tuple[list[Gene], Key, int]:
    return _search(domain, planner, timing, None, time_limit, seed)


def _parallel(
    domain: Domain,
    planner: str,
    timing: str,
    time_limit: float,
    seed: int,
    workers: int,
    backend: str,
) -> list[tuple[list[Gene], Key, int]]:
    seeds = [seed * 1000 + w for w in range(workers)]
    if backend == "ray":
        try:
            import ray
        except ImportError:
            raise PlanningError("backend 'ray' needs Ray: pip install 'mhandling[ray]'") from None
        if not ray.is_initialized():  # joins a running cluster, or starts a local one
            ray.init(include_dashboard=False, log_to_driver=False)
        task = ray.remote(_worker)
        ref = ray.put(domain)
        return list(ray.get([task.remote(ref, planner, timing, time_limit, s) for s in seeds]))
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(_worker, domain, planner, timing, time_limit, s) for s in seeds]
        return [f.result() for f in futures]
