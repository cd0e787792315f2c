"""Queue orders for the time-varying planners: FIFO, the best order, and order search.

The planners ``sipp`` and ``paper`` plan objects one after another, each by shortest time given
the ones before it (:class:`mhandling.planner.QueuePlanner`); the result depends on the order.
Every order keeps each object's release time: an object planned earlier in the order than one
released before it still starts no earlier than its own release. ``--order``:

* ``fifo``: the queue as given (the paper). Keep it when the queue must stay in order.
* ``best``: every order, depth first with branch and bound (an order's prefix is never
  replanned, and a prefix whose makespan, or the release plus shortest path of an object still
  to come, reaches the best makespan found so far is cut). Exact over orders, for at most
  :data:`BEST_MAX` objects; FIFO is the first order tried, so ties keep FIFO.
* ``search``: FIFO as the incumbent, then orders from priority rules that use the lower bounds
  of :mod:`mhandling.bounds` (earliest possible delivery first; release, then longest
  shortest path first; longest shortest path first; earliest arrival at the busiest shared
  end-effector first), then local search (move one object to another place in the order; all
  moves for short queues, random ones for long queues) with random restarts, until
  ``time_limit`` [s] or until the makespan reaches the lower bound. It keeps the incumbent
  unless an order is strictly better, so it is never worse than ``fifo``. With ``workers > 1``
  independent searches (other seeds) run in separate processes (:mod:`concurrent.futures`), or
  as Ray tasks with ``backend="ray"`` when Ray is installed (``pip install mhandling[ray]``; a
  running cluster is used when ``ray.init`` finds one, a local one is started otherwise).

Orders are compared by skipped objects first, then makespan, then the sum of delivery times
(the tie-breaker lets local search cross plateaus of equal makespan).
"""

from __future__ import annotations

import concurrent.futures
import itertools
import math
import random
import time
from collections.abc import Sequence
from dataclasses import dataclass

from mhandling.bounds import lower_bound
from mhandling.domain import Domain
from mhandling.errors import PlanningError
from mhandling.plan import Plan
from mhandling.planner import Checker, QueuePlanner

ORDERS = ("fifo", "best", "search")
BACKENDS = ("processes", "ray")
BEST_MAX = 9  #: most objects for which ``best`` tries every order
EPS = 1e-6

#: (skipped objects, makespan [s], sum of delivery times [s]): smaller is better.
Key = tuple[int, float, float]


@dataclass(frozen=True)
class OrderStats:
    """What an order search did."""

    order: tuple[str, ...]  #: object names in planning order
    key: Key
    evaluated: int  #: orders planned (whole or from a shared prefix)
    seconds: float


class _Orders:
    """Plans orders given as index lists, replanning only past their common prefix."""

    def __init__(
        self, domain: Domain, planner: str, timing: str, checker: Checker | None
    ) -> None:
        self.domain = domain
        self.queue = QueuePlanner(domain, planner, timing=timing, checker=checker)
        self.pushed: list[int] = []
        self.evaluated = 0

    def set_prefix(self, prefix: Sequence[int]) -> None:
        k = 0
        while k < len(self.pushed) and k < len(prefix) and self.pushed[k] == prefix[k]:
            k += 1
        while len(self.pushed) > k:
            self.queue.pop()
            self.pushed.pop()
        for i in prefix[k:]:
            self.queue.push(self.domain.objects[i])
            self.pushed.append(i)

    def key(self) -> Key:
        skipped = 0
        makespan = total = 0.0
        for _, op, _ in self.queue.stack:
            t = op.delivered_at
            if t is None:
                skipped += 1
            else:
                makespan = max(makespan, t)
                total += t
        return (skipped, makespan, total)

    def evaluate(self, order: Sequence[int]) -> Key:
        self.set_prefix(order)
        self.evaluated += 1
        return self.key()


def better(a: Key, b: Key) -> bool:
    """Whether ``a`` is strictly better than ``b`` (times compared to 1 µs)."""
    if a[0] != b[0]:
        return a[0] < b[0]
    if abs(a[1] - b[1]) > EPS:
        return a[1] < b[1]
    return a[2] < b[2] - EPS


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
) -> Plan:
    """Plan ``domain`` with ``planner`` in the queue order chosen by ``order``.

    Args:
        domain: The factory and its queue.
        planner: ``sipp`` or ``paper``.
        order: ``fifo``, ``best`` or ``search`` (see the module docstring).
        timing: As for :func:`mhandling.planner.plan_domain`.
        checker: As for :func:`mhandling.planner.plan_domain` (one process only).
        time_limit: Wall time [s] of ``search`` (each worker's).
        seed: Seed of the random moves of ``search``.
        workers: Independent searches run in parallel (``search`` only).
        backend: ``processes`` or ``ray`` for ``workers > 1``.

    The plan's ``extra`` holds ``order`` (the option) and ``queue`` (the planning order).

    Raises:
        PlanningError: For an unknown option, ``best`` on more than :data:`BEST_MAX` objects,
            or ``backend="ray"`` without Ray installed.
    """
    result = order_search(
        domain, planner, order, timing=timing, checker=checker, time_limit=time_limit,
        seed=seed, workers=workers, backend=backend,
    )
    names = {o.name: i for i, o in enumerate(domain.objects)}
    orders = _Orders(domain, planner, timing, checker)
    orders.set_prefix([names[n] for n in result.order])
    plan = orders.queue.plan()
    plan.extra.update({"order": order, "queue": list(result.order)})
    return plan


def order_search(
    domain: Domain,
    planner: str = "sipp",
    order: str = "search",
    *,
    timing: str = "late",
    checker: Checker | None = None,
    time_limit: float = 1.0,
    seed: int = 0,
    workers: int = 1,
    backend: str = "processes",
) -> OrderStats:
    """The planning order that :func:`plan_ordered` uses, with what finding it cost."""
    if order not in ORDERS:
        raise PlanningError(f"unknown order {order!r}; choose one of {', '.join(ORDERS)}")
    if backend not in BACKENDS:
        raise PlanningError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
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
        key = orders.evaluate(range(n))
        return _stats(domain, list(range(n)), key, orders.evaluated, t0)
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


def _stats(domain: Domain, order: list[int], key: Key, evaluated: int, t0: float) -> OrderStats:
    names = tuple(domain.objects[i].name for i in order)
    return OrderStats(names, key, evaluated, time.perf_counter() - t0)


def _best(
    domain: Domain, planner: str, timing: str, checker: Checker | None, t0: float
) -> OrderStats:
    orders = _Orders(domain, planner, timing, checker)
    n = len(domain.objects)
    earliest = [b.earliest for b in lower_bound(domain).objects]
    best_order = list(range(n))
    best_key = orders.evaluate(best_order)

    def dfs(prefix: list[int], rest: list[int]) -> None:
        nonlocal best_order, best_key
        orders.set_prefix(prefix)
        key = orders.key()
        if not rest:
            orders.evaluated += 1
            if better(key, best_key):
                best_order, best_key = list(prefix), key
            return
        bound = max([key[1]] + [earliest[i] for i in rest])
        if key[0] > best_key[0] or (key[0] == best_key[0] and bound >= best_key[1] - EPS):
            return  # nothing below can be strictly better
        for i in rest:
            dfs([*prefix, i], [j for j in rest if j != i])

    dfs([], list(range(n)))
    return _stats(domain, best_order, best_key, orders.evaluated, t0)


def _rules(domain: Domain) -> list[list[int]]:
    """Orders from priority rules on the objects' lower bounds (see the module docstring)."""
    bounds = lower_bound(domain).objects
    n = len(domain.objects)
    release = [o.release for o in domain.objects]
    earliest = [b.earliest for b in bounds]
    path = [b.earliest - o.release for b, o in zip(bounds, domain.objects, strict=True)]
    head = [max((r for _, r, _, _ in b.through), default=b.earliest) for b in bounds]
    idx = range(n)
    return [
        sorted(idx, key=lambda i: (earliest[i], i)),
        sorted(idx, key=lambda i: (release[i], -path[i], i)),
        sorted(idx, key=lambda i: (-path[i], release[i], i)),
        sorted(idx, key=lambda i: (head[i], i)),
    ]


def _search(
    domain: Domain,
    planner: str,
    timing: str,
    checker: Checker | None,
    time_limit: float,
    seed: int,
) -> tuple[list[int], Key, int]:
    """Iterated local search over orders from FIFO and the priority rules."""
    deadline = time.perf_counter() + time_limit
    rng = random.Random(f"mhandling.order/{seed}")
    orders = _Orders(domain, planner, timing, checker)
    n = len(domain.objects)
    floor = lower_bound(domain).value + EPS  # no order can beat it: stop there
    best = list(range(n))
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


def _descend(
    orders: _Orders, order: list[int], key: Key, rng: random.Random, deadline: float
) -> tuple[list[int], Key]:
    """First-improvement descent over single moves (all of them for short queues)."""
    n = len(order)
    improved = True
    while improved and time.perf_counter() < deadline:
        improved = False
        if n <= 12:
            moves = [(i, j) for i, j in itertools.product(range(n), range(n)) if i != j]
            rng.shuffle(moves)
        else:
            moves = [(rng.randrange(n), rng.randrange(n)) for _ in range(4 * n)]
        for i, j in moves:
            if time.perf_counter() > deadline:
                break
            if i == j:
                continue
            cand = list(order)
            cand.insert(j, cand.pop(i))
            k = orders.evaluate(cand)
            if better(k, key):
                order, key, improved = cand, k, True
                break
    return order, key


def _worker(
    domain: Domain, planner: str, timing: str, time_limit: float, seed: int
) -> tuple[list[int], Key, int]:
    return _search(domain, planner, timing, None, time_limit, seed)


def _parallel(
    domain: Domain,
    planner: str,
    timing: str,
    time_limit: float,
    seed: int,
    workers: int,
    backend: str,
) -> list[tuple[list[int], Key, int]]:
    seeds = [seed * 1000 + w for w in range(workers)]
    if backend == "ray":
        try:
            import ray
        except ImportError:
            raise PlanningError(
                "backend 'ray' needs Ray: pip install 'mhandling[ray]'"
            ) from None
        if not ray.is_initialized():
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        task = ray.remote(_worker)
        ref = ray.put(domain)
        return list(ray.get([task.remote(ref, planner, timing, time_limit, s) for s in seeds]))
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [
            pool.submit(_worker, domain, planner, timing, time_limit, s) for s in seeds
        ]
        return [f.result() for f in futures]
