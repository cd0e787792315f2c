"""Whether plans predict their runs (``mhandling bench honesty``).

:func:`bench_honesty` plans each scenario once with the kinematic check and executes the plan
over motion-planning seeds in each mode, and once per seeded perturbation of the scenario's
speeds, overheads and handling times (:func:`perturbed`, planned anew). :func:`targets` judges
the rows against the targets of issue 15 (:data:`RATIO_TARGET`, :data:`FIG8_BEFORE`, ...).
Makespans in seconds. See docs/benchmarks.md#honesty-bench-honesty.
"""

from __future__ import annotations

import os
import random
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.table import Table

from mhandling.options import RUN_MODES, Dispatch, Durations, Mode

if TYPE_CHECKING:
    from mhandling.io.scenario import Scenario
    from mhandling.pipeline import KinematicPlan

#: the highest executed/planned makespan ratio per mode
RATIO_TARGET: Mapping[str, float] = {Mode.KINEMATIC: 1.10, Mode.PHYSICS: 1.15}
#: the Fig. 8 factory (two mobile robots) and the one with one mobile robot
FIG8, FIG8_ONE_MOBILE = "two_arms_two_mobiles", "two_arms_one_mobile"
#: Fig. 8's executed makespan before issue 15 (kinematic, seed 0) [s] ...
FIG8_BEFORE = 70.4
#: ... of which at most this fraction is the target
FIG8_FRACTION = 0.7
#: the run with two mobile robots at most this fraction of the run with one
SECOND_MOBILE_FRACTION = 0.8
#: relative spread of the perturbed speeds, overheads and handling times
SPREAD = 0.2
#: the perturbed fields of an end-effector
PERTURBED_FIELDS = ("speed", "empty_speed", "move_overhead", "handling_time")
#: seed of the first perturbation (the others follow)
PERTURB_SEED = 1000


def perturbed(scenario: Scenario, seed: int, spread: float = SPREAD) -> Scenario:
    """``scenario`` with each end-effector's speeds, move overhead and handling time scaled
    by its own factor drawn uniformly in ``[1 - spread, 1 + spread]`` (seeded)."""
    rng = random.Random(seed)
    ees = []
    for ee in scenario.end_effectors:
        factors = {f: rng.uniform(1.0 - spread, 1.0 + spread) for f in PERTURBED_FIELDS}
        ees.append(replace(ee, **{f: getattr(ee, f) * x for f, x in factors.items()}))
    return replace(scenario, end_effectors=tuple(ees), name=f"{scenario.name}~{seed}")


@dataclass(frozen=True)
class Case:
    """One run of the benchmark: a scenario (perturbed when ``perturbation`` is set), a mode,
    a motion seed, and how the run plans and dispatches (the run's defaults)."""

    name: str
    scenario: Scenario
    mode: str
    seed: int
    perturbation: int | None = None
    durations: str = Durations.MOTION
    dispatch: str = Dispatch.TIMELINE


def cases(
    scenarios: Mapping[str, Scenario],
    modes: Sequence[str],
    seeds: Sequence[int],
    perturbations: int,
    *,
    durations: str = Durations.MOTION,
    dispatch: str = Dispatch.TIMELINE,
) -> list[Case]:
    """The runs of :func:`bench_honesty`: every scenario in every mode on every seed, then
    ``perturbations`` perturbed variants of every scenario (kinematic, seed 0)."""
    out = [
        Case(n, sc, m, s, None, durations, dispatch)
        for n, sc in scenarios.items()
        for m in modes
        for s in seeds
    ]
    for n, sc in scenarios.items():
        for i in range(perturbations):
            p = PERTURB_SEED + i
            out.append(Case(n, perturbed(sc, p), Mode.KINEMATIC, 0, p, durations, dispatch))
    return out


#: per worker process, the plans made so far (a scenario is planned once per process)
_PLANS: dict[str, KinematicPlan] = {}


def run_case(case: Case) -> dict[str, Any]:
    """Plan ``case``'s scenario (once per process), execute it and return its row:
    ``scenario``, ``mode``, ``seed``, ``perturbation``, ``planned`` and ``executed``
    makespans [s], ``ratio``, ``delivered``, ``objects``, ``collisions`` and
    ``longest_wait`` (the longest a move waited for its goal to clear [s])."""
    from mhandling.pipeline import execute_plan, plan_with_kinematics
    from mhandling.sim.render import ensure_gl

    ensure_gl()
    key = f"{case.scenario.name}/{case.durations}"
    if key not in _PLANS:
        _PLANS[key] = plan_with_kinematics(case.scenario, durations=case.durations)
    planned = _PLANS[key]
    report = execute_plan(case.scenario, planned, case.mode, seed=case.seed, dispatch=case.dispatch)
    plan_ms, run_ms = report["planned_makespan"] or 0.0, report["executed_makespan"] or 0.0
    return {
        "scenario": case.name,
        "mode": case.mode,
        "seed": case.seed,
        "perturbation": case.perturbation,
        "planned": plan_ms,
        "executed": run_ms,
        "ratio": run_ms / plan_ms if plan_ms > 0 else None,
        "delivered": len(report["delivered"]),
        "objects": sum(len(report[k]) for k in ("delivered", "undelivered", "skipped")),
        "collisions": len(report["collisions"]),
        "longest_wait": longest_wait(report["timeline"]["events"]),
    }


def longest_wait(events: Iterable[Mapping[str, Any]]) -> float:
    """The longest time [s] between a ``wait ACTION`` event and that action's start, skip or
    failure (to the last event when it never came)."""
    since: dict[str, float] = {}
    longest, last = 0.0, 0.0
    for e in events:
        t, text = float(e["t"]), str(e["text"])
        last = t
        verb, _, rest = text.partition(" ")
        action = rest.split(":", 1)[0]
        if verb == "wait":
            since.setdefault(action, t)
        elif verb in ("start", "skip", "fail") and action in since:
            longest = max(longest, t - since.pop(action))
    for t in since.values():
        longest = max(longest, last - t)
    return longest


def clean(row: Mapping[str, Any]) -> bool:
    """Whether a run delivered every object without a collision."""
    return bool(row["delivered"] == row["objects"] and row["collisions"] == 0)


@dataclass(frozen=True)
class Target:
    """A target of the benchmark, what was measured, and whether it was met (None: not
    measured by this run)."""

    name: str
    goal: str
    measured: str
    met: bool | None


def targets(rows: Sequence[Mapping[str, Any]], wait_limit: float) -> list[Target]:
    """The targets of issue 15 judged on ``rows`` (:func:`run_case`); a perturbed run
    deadlocks when a move waited ``wait_limit`` [s] or more."""
    out: list[Target] = []
    plain = [r for r in rows if r["perturbation"] is None]
    for mode, limit in RATIO_TARGET.items():
        mine = [r for r in plain if r["mode"] == mode and r["ratio"] is not None]
        if not mine:
            out.append(
                Target(f"executed/planned, {mode}", f"<= {limit:.2f} on every run", "not run", None)
            )
            continue
        worst = max(mine, key=lambda r: r["ratio"])
        out.append(
            Target(
                f"executed/planned, {mode}",
                f"<= {limit:.2f} on every run",
                f"worst {worst['ratio']:.2f} ({worst['scenario']}, seed {worst['seed']})",
                worst["ratio"] <= limit,
            )
        )
    kinematic = [r for r in plain if r["mode"] == Mode.KINEMATIC]
    seed0 = min((r["seed"] for r in kinematic), default=0)
    first = {r["scenario"]: r["executed"] for r in kinematic if r["seed"] == seed0}
    goal = FIG8_FRACTION * FIG8_BEFORE
    if FIG8 in first:
        out.append(
            Target(
                "Fig. 8 run (kinematic)",
                f"<= {goal:.1f} s ({FIG8_FRACTION:.0%} of {FIG8_BEFORE} s)",
                f"{first[FIG8]:.1f} s",
                first[FIG8] <= goal,
            )
        )
    else:
        out.append(Target("Fig. 8 run (kinematic)", f"<= {goal:.1f} s", "not run", None))
    if FIG8 in first and FIG8_ONE_MOBILE in first:
        ratio = first[FIG8] / first[FIG8_ONE_MOBILE]
        out.append(
            Target(
                "two mobile robots / one",
                f"<= {SECOND_MOBILE_FRACTION:.2f}",
                f"{ratio:.2f} ({first[FIG8]:.1f} / {first[FIG8_ONE_MOBILE]:.1f} s)",
                ratio <= SECOND_MOBILE_FRACTION,
            )
        )
    else:
        goal_text = f"<= {SECOND_MOBILE_FRACTION:.2f}"
        out.append(Target("two mobile robots / one", goal_text, "not run", None))
    for mode in (m for m in RUN_MODES if any(r["mode"] == m for r in plain)):
        mine = [r for r in plain if r["mode"] == mode]
        bad = sorted({f"{r['scenario']}@{r['seed']}" for r in mine if not clean(r)})
        out.append(
            Target(
                f"clean runs, {mode}",
                "every object delivered, no collision",
                f"{len(mine) - len(bad)}/{len(mine)}"
                + (f" (not: {', '.join(bad)})" if bad else ""),
                not bad,
            )
        )
    shaken = [r for r in rows if r["perturbation"] is not None]
    if shaken:
        bad = sorted(
            f"{r['scenario']}~{r['perturbation']}"
            for r in shaken
            if not clean(r) or r["longest_wait"] >= wait_limit
        )
        out.append(
            Target(
                f"perturbed ±{SPREAD:.0%}",
                "every object delivered, no deadlock",
                f"{len(shaken) - len(bad)}/{len(shaken)}"
                + (f" (not: {', '.join(bad)})" if bad else ""),
                not bad,
            )
        )
    return out


def bench_honesty(
    scenarios: Mapping[str, Scenario],
    *,
    modes: Sequence[str] = RUN_MODES,
    seeds: Sequence[int] = range(10),
    perturbations: int = 3,
    jobs: int | None = None,
    durations: str = Durations.MOTION,
    dispatch: str = Dispatch.TIMELINE,
    console: Console | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[dict[str, Any]], list[Target]]:
    """Run :func:`cases` (``jobs`` processes, default one per core; plans with
    ``durations``, runs with ``dispatch``), print :func:`honesty_table` and
    :func:`targets_table`, and return the rows and the targets. ``progress(done, total)`` is
    called after each run."""
    from mhandling.sim.execution.executor import WAIT_LIMIT

    todo = cases(scenarios, modes, seeds, perturbations, durations=durations, dispatch=dispatch)
    jobs = max(1, jobs if jobs is not None else (os.cpu_count() or 1))
    rows: list[dict[str, Any]] = []
    if jobs == 1:
        for case in todo:
            rows.append(run_case(case))
            if progress is not None:
                progress(len(rows), len(todo))
    else:
        with ProcessPoolExecutor(jobs) as pool:
            for row in pool.map(run_case, todo):
                rows.append(row)
                if progress is not None:
                    progress(len(rows), len(todo))
    judged = targets(rows, WAIT_LIMIT)
    out = console or Console()
    out.print(honesty_table(rows))
    out.print(targets_table(judged))
    return rows, judged


def honesty_table(rows: Sequence[Mapping[str, Any]]) -> Table:
    """Per scenario and mode (perturbed runs apart): the planned makespan, the executed
    makespans over the seeds, the worst ratio, the clean runs and the longest wait."""
    table = Table(title="Planned and executed makespans \\[s] over motion seeds")
    for col in ("scenario", "mode", "runs", "planned", "executed", "worst ratio"):
        table.add_column(col, justify="left" if col in ("scenario", "mode") else "right")
    table.add_column("clean", justify="right")
    table.add_column("longest wait", justify="right")
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        name = r["scenario"] if r["perturbation"] is None else f"{r['scenario']} ±{SPREAD:.0%}"
        groups.setdefault((name, r["mode"]), []).append(r)
    for (name, mode), mine in groups.items():
        planned = sorted({round(r["planned"], 2) for r in mine})
        executed = [r["executed"] for r in mine]
        ratios = [r["ratio"] for r in mine if r["ratio"] is not None]
        table.add_row(
            name,
            mode,
            str(len(mine)),
            "/".join(f"{p:.1f}" for p in planned)
            if len(planned) <= 2
            else f"{planned[0]:.1f}-{planned[-1]:.1f}",
            f"{min(executed):.1f}-{max(executed):.1f}"
            if len(executed) > 1
            else f"{executed[0]:.1f}",
            f"{max(ratios):.2f}" if ratios else "-",
            f"{sum(clean(r) for r in mine)}/{len(mine)}",
            f"{max(r['longest_wait'] for r in mine):.1f}",
        )
    return table


def targets_table(judged: Sequence[Target]) -> Table:
    """The targets with what was measured and whether it was met."""
    table = Table(title="Targets of issue 15")
    for col in ("target", "goal", "measured", "met"):
        table.add_column(col)
    marks = {True: "[green]met[/green]", False: "[red]missed[/red]", None: "not run"}
    for t in judged:
        table.add_row(t.name, t.goal, t.measured, marks[t.met])
    return table
