"""Planning benchmarks on generated line factories (``mhandling bench plan``, ``bench quality``).

:func:`bench_plan` plans factories of growing size with each planner: planning time per object
[ms] (mean, first and last tenth of the queue), total wall and processor time [s], makespan [s],
skipped objects, and whether :func:`validate_plan` accepts the plan (:func:`invalid_rows`);
:func:`fit_growth` fits how an object's time grows with the objects planned before it.
:func:`bench_quality` compares fifo, order search and CP-SAT makespans on small factories.
See docs/benchmarks.md.
"""

from __future__ import annotations

import cProfile
import io
import math
import pstats
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from rich import box
from rich.console import Console
from rich.table import Table

from mhandling.planning.generate import line_factory
from mhandling.planning.planner import PlanStats
from mhandling.planning.solve import solve
from mhandling.plans.validate import validate_plan, violations

#: (arms, mobile robots, conveyors, objects): factories of growing size ...
Size = tuple[int, int, int, int]
SCALE_SIZES: tuple[Size, ...] = ((2, 1, 0, 10), (4, 2, 0, 25), (6, 3, 0, 50), (10, 4, 0, 100))
#: ... a sweep over the number of objects at the largest one ...
SWEEP_SIZES: tuple[Size, ...] = ((10, 4, 0, 10), (10, 4, 0, 25), (10, 4, 0, 50))
#: ... and the factory of issue "Beyond FIFO": 20 arms, 8 mobile robots, 3 conveyors, 500 objects.
LARGE_SIZES: tuple[Size, ...] = ((20, 8, 3, 100), (20, 8, 3, 500))
DEFAULT_SIZES = SCALE_SIZES + SWEEP_SIZES + LARGE_SIZES
#: Small factories for a smoke run.
QUICK_SIZES: tuple[Size, ...] = ((2, 1, 0, 10), (4, 2, 0, 25))
TARGET_MS = 10.0  #: target planning time per object at the largest size [ms]
TARGET_LARGE_S = 10.0  #: target total planning time of the largest factory with fifo [s]


@dataclass(frozen=True)
class Growth:
    """How the planning time of object ``k`` grows with ``k`` (objects planned before it).

    Attributes:
        intercept_ms: Fitted time of the first object [ms].
        slope_us: Fitted extra time per object already planned [µs per object].
        exponent: ``p`` of the fit ``time ~ (k + 1) ** p`` (1: linear growth, 0: none).
        ratio: Mean time of the last tenth of the queue over that of the first tenth.
    """

    intercept_ms: float
    slope_us: float
    exponent: float
    ratio: float


@dataclass(frozen=True)
class BenchRow:
    """One planning run: a planner on one generated factory."""

    planner: str
    arms: int
    mobiles: int
    objects: int
    end_effectors: int
    ms_per_object: float  #: mean planning time per object [ms]
    ms_first: float  #: mean over the first tenth of the queue [ms]
    ms_last: float  #: mean over the last tenth of the queue [ms]
    total_s: float  #: wall time of the whole plan, command merging included [s]
    makespan: float  #: [s]
    skipped: int
    valid: bool  #: whether validate_plan found no violation
    seconds: tuple[float, ...] = field(default=(), repr=False)  #: per object [s], queue order
    conveyors: int = 0
    cpu_s: float = math.nan  #: processor time of the whole plan [s] (wall time on a busy machine)
    seed: int = 0
    violations: tuple[str, ...] = ()  #: what validate_plan found, as ``RULE: MESSAGE``

    @property
    def growth(self) -> Growth:
        return fit_growth(self.seconds)

    @property
    def label(self) -> str:
        """The run in words: planner, factory and seed."""
        return (
            f"{self.planner} on {self.arms} arms, {self.mobiles} mobiles, {self.conveyors} "
            f"conveyors, {self.objects} objects, seed {self.seed}"
        )


def _tenths(seconds: Sequence[float]) -> tuple[float, float]:
    """Mean [ms] over the first and over the last tenth (at least one object) of ``seconds``."""
    if not seconds:
        return (math.nan, math.nan)
    n = max(1, len(seconds) // 10)
    return (1e3 * sum(seconds[:n]) / n, 1e3 * sum(seconds[-n:]) / n)


def fit_growth(seconds: Sequence[float]) -> Growth:
    """Least-squares fits of per-object planning times ``seconds`` [s] against queue index."""
    first, last = _tenths(seconds)
    if len(seconds) < 2:
        ms = 1e3 * seconds[0] if seconds else math.nan
        return Growth(ms, math.nan, math.nan, last / first if seconds else math.nan)
    k = np.arange(len(seconds), dtype=float)
    t = np.asarray(seconds, dtype=float)
    slope, intercept = np.polyfit(k, t, 1)
    exponent = np.polyfit(np.log(k + 1), np.log(np.maximum(t, 1e-9)), 1)[0]
    return Growth(1e3 * float(intercept), 1e6 * float(slope), float(exponent), last / first)


def run_one(
    n_arms: int, n_mobiles: int, n_objects: int, planner: str, seed: int = 0, n_conveyors: int = 0
) -> BenchRow:
    """Plan one generated factory with ``planner`` and measure it."""
    domain = line_factory(n_arms, n_mobiles, n_objects, seed, n_conveyors=n_conveyors)
    stats = PlanStats()
    c0 = time.process_time()
    t0 = time.perf_counter()
    # validated below, not raised
    plan = solve(domain, planner, stats=stats, check=False, annotate=False)
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0
    broken = tuple(str(v) for v in violations(plan, domain))
    seconds = tuple(stats.seconds)
    first, last = _tenths(seconds)
    mean = 1e3 * sum(seconds) / len(seconds) if seconds else math.nan
    return BenchRow(
        planner,
        n_arms,
        n_mobiles,
        n_objects,
        len(domain.end_effectors),
        mean,
        first,
        last,
        total,
        plan.makespan,
        len(plan.skipped),
        not broken,
        seconds,
        n_conveyors,
        cpu,
        seed,
        broken,
    )


def invalid_rows(rows: Iterable[BenchRow]) -> list[str]:
    """One line per run whose plan the validator rejects: the run and its first violation."""
    return [
        f"invalid plan: {r.label}: {r.violations[0]}"
        + (f" (and {len(r.violations) - 1} more)" if len(r.violations) > 1 else "")
        for r in rows
        if not r.valid
    ]


def bench_plan(
    sizes: Iterable[Size] = DEFAULT_SIZES,
    planners: Sequence[str] = ("sipp", "paper"),
    seed: int = 0,
    console: Console | None = None,
) -> list[BenchRow]:
    """Plan a generated factory per size ``(arms, mobiles, conveyors, objects)`` and planner;
    print a table.

    Args:
        sizes: Factories to plan, in order.
        planners: Planners to run on each (see :data:`mhandling.options.QUEUE_PLANNERS`).
        seed: Seed of the generated factories.
        console: Where the tables go; a new rich console on standard output when ``None``.
    """
    rows = [run_one(a, m, n, p, seed, c) for a, m, c, n in sizes for p in planners]
    console = console if console is not None else Console()
    console.print(bench_table(rows, seed))
    console.print(growth_table(rows))
    return rows


def bench_table(rows: Sequence[BenchRow], seed: int = 0) -> Table:
    """The runs as a rich table (fits 80 columns); mean times above :data:`TARGET_MS` in red."""
    table = Table(
        title=f"planning on generated line factories (seed {seed})",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
        caption="EEs: end-effectors; times per object in ms",
    )
    table.add_column("planner", no_wrap=True)
    for name in (
        "arms",
        "mob",
        "conv",
        "obj",
        "EEs",
        "mean",
        "first\n10%",
        "last\n10%",
        "total\n\\[s]",
        "cpu\n\\[s]",
        "makespan\n\\[s]",
        "skip",
    ):
        table.add_column(name, justify="right", no_wrap=True)
    table.add_column("valid", no_wrap=True)
    for r in rows:
        mean = f"{r.ms_per_object:.2f}"
        table.add_row(
            r.planner,
            str(r.arms),
            str(r.mobiles),
            str(r.conveyors),
            str(r.objects),
            str(r.end_effectors),
            f"[red]{mean}[/red]" if r.ms_per_object > TARGET_MS else mean,
            f"{r.ms_first:.2f}",
            f"{r.ms_last:.2f}",
            f"{r.total_s:.3f}",
            f"{r.cpu_s:.3f}",
            f"{r.makespan:.1f}",
            f"[yellow]{r.skipped}[/yellow]" if r.skipped else "0",
            "yes" if r.valid else "[red]NO[/red]",
        )
    return table


def growth_table(rows: Sequence[BenchRow]) -> Table:
    """Per run, the fit of object ``k``'s planning time against ``k`` (:func:`fit_growth`)."""
    table = Table(
        title="time of object k against k, the objects already planned",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
        caption="time ~ first + slope k;  time ~ (k + 1) ** p",
    )
    table.add_column("planner", no_wrap=True)
    table.add_column("arms mob conv obj")
    for name in ("first \\[ms]", "slope \\[µs/object]", "exponent p", "last/first"):
        table.add_column(name, justify="right", no_wrap=True)
    for r in rows:
        g = r.growth
        table.add_row(
            r.planner,
            f"{r.arms} {r.mobiles} {r.conveyors} {r.objects}",
            f"{g.intercept_ms:.2f}",
            f"{g.slope_us:.1f}",
            f"{g.exponent:.2f}",
            f"{g.ratio:.2f}",
        )
    return table


def profile_plan(
    n_arms: int = 10,
    n_mobiles: int = 4,
    n_objects: int = 100,
    planner: str = "sipp",
    seed: int = 0,
    top: int = 20,
) -> str:
    """cProfile of planning one generated factory: the ``top`` functions by own time, as text."""
    domain = line_factory(n_arms, n_mobiles, n_objects, seed)
    profiler = cProfile.Profile()
    profiler.enable()
    solve(domain, planner, annotate=False)
    profiler.disable()
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(top)
    return out.getvalue()


# --------------------------------------------------------------------------- quality

#: (arms, mobile robots, objects, seed): the fixed set of small factories of ``bench quality``.
QUALITY_SET: tuple[tuple[int, int, int, int], ...] = (
    (2, 1, 4, 0),
    (2, 1, 5, 1),
    (2, 2, 4, 2),
    (2, 2, 6, 3),
    (3, 1, 5, 4),
    (3, 1, 6, 5),
    (3, 2, 4, 6),
    (3, 2, 6, 7),
)
#: two factories of that set for a smoke run
QUICK_QUALITY_SET = QUALITY_SET[:2]
TARGET_SEARCH_RATIO = 1.03  #: target mean makespan of ``search`` over the CP-SAT optimum
TARGET_SEARCH_S = 1.0  #: target time of ``search`` per factory [s]
TARGET_CPSAT_S = 30.0  #: target time for CP-SAT to prove optimality [s]


@dataclass(frozen=True)
class QualityRow:
    """One small factory planned by ``sipp`` in FIFO order, with order search, and by CP-SAT.

    Makespans and the lower bound in [s], times in [s].
    """

    arms: int
    mobiles: int
    objects: int
    seed: int
    fifo: float
    fifo_s: float
    search: float
    search_s: float
    cpsat: float
    cpsat_s: float
    cpsat_status: str
    optimal: bool
    bound: float  #: the best lower bound known (CP-SAT's or the combinatorial one)
    valid: bool  #: every plan of the row passes validate_plan

    @property
    def reference(self) -> float:
        """The CP-SAT makespan: the optimum when :attr:`optimal`."""
        return self.cpsat


def quality_one(
    arms: int, mobiles: int, objects: int, seed: int, *, search_time: float, cpsat_time: float
) -> QualityRow:
    """Plan one small factory with ``fifo``, ``search`` and ``cpsat`` and compare them."""
    from mhandling.planning.cpsat import CpsatInfo, plan_cpsat
    from mhandling.planning.solve import annotate_bound

    domain = line_factory(arms, mobiles, objects, seed)
    t0 = time.perf_counter()
    fifo = solve(domain, "sipp", "fifo", annotate=False)
    t1 = time.perf_counter()
    search = solve(domain, "sipp", "search", time_limit=search_time, annotate=False)
    t2 = time.perf_counter()
    info = CpsatInfo()
    cpsat = plan_cpsat(domain, time_limit=cpsat_time, incumbent=search, info=info)
    t3 = time.perf_counter()
    annotate_bound(domain, cpsat)
    valid = all(not validate_plan(p, domain) for p in (fifo, search, cpsat))
    return QualityRow(
        arms,
        mobiles,
        objects,
        seed,
        fifo.makespan,
        t1 - t0,
        search.makespan,
        t2 - t1,
        cpsat.makespan,
        t3 - t2,
        info.status,
        bool(cpsat.extra["optimal"]),
        float(cpsat.extra["lower_bound"]),
        valid,
    )


def bench_quality(
    factories: Iterable[tuple[int, int, int, int]] = QUALITY_SET,
    *,
    search_time: float = TARGET_SEARCH_S,
    cpsat_time: float = TARGET_CPSAT_S,
    console: Console | None = None,
) -> list[QualityRow]:
    """Plan each small factory ``(arms, mobiles, objects, seed)``; print the quality table."""
    rows = [
        quality_one(a, m, n, s, search_time=search_time, cpsat_time=cpsat_time)
        for a, m, n, s in factories
    ]
    console = console if console is not None else Console()
    console.print(quality_table(rows, search_time, cpsat_time))
    return rows


def quality_table(rows: Sequence[QualityRow], search_time: float, cpsat_time: float) -> Table:
    """The rows with their ratios to the CP-SAT makespan, and a line of means."""
    table = Table(
        title="plan quality on small generated factories (planner sipp)",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
        caption=f"factory: arms-mobiles-objects/seed; makespans \\[s]; ratios to CP-SAT's; "
        f"times \\[s], search {search_time:g} s and CP-SAT {cpsat_time:g} s at most; opt: "
        "CP-SAT proved optimality; bound: best lower bound \\[s]",
    )
    for name in (
        "factory",
        "fifo",
        "search",
        "cpsat",
        "fifo\nratio",
        "search\nratio",
        "search\ntime",
        "cpsat\ntime",
        "opt",
        "bound",
        "valid",
    ):
        table.add_column(name, justify="right", no_wrap=True)
    for r in rows:
        table.add_row(
            f"{r.arms}-{r.mobiles}-{r.objects}/{r.seed}",
            f"{r.fifo:.1f}",
            f"{r.search:.1f}",
            f"{r.cpsat:.1f}",
            f"{r.fifo / r.reference:.3f}",
            f"{r.search / r.reference:.3f}",
            f"{r.search_s:.2f}",
            f"{r.cpsat_s:.1f}",
            "yes" if r.optimal else "no",
            f"{r.bound:.1f}",
            "yes" if r.valid else "[red]NO[/red]",
        )
    if rows:
        n = len(rows)
        table.add_row(
            "mean",
            "",
            "",
            "",
            f"{sum(r.fifo / r.reference for r in rows) / n:.3f}",
            f"{sum(r.search / r.reference for r in rows) / n:.3f}",
            f"{sum(r.search_s for r in rows) / n:.2f}",
            f"{sum(r.cpsat_s for r in rows) / n:.1f}",
            f"{sum(r.optimal for r in rows)}/{n}",
            "",
            "",
        )
    return table
