"""Whether the environments agree with the simulator (``mhandling bench agreement``, issue 15
point 6): the expert's makespan in abstract mode and in kinematic (or physics) mode, with the
same (motion) durations, per environment and seed, and their ratio.

:func:`expert_episode` runs one episode of :class:`~mhandling.policies.expert.ExpertPolicy`;
:func:`bench_agreement` runs every environment in both modes over the seeds and prints the
table with the target (:data:`AGREEMENT_TARGET`). Makespans in seconds. See
docs/benchmarks.md#agreement-bench-agreement.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from rich.console import Console
from rich.table import Table

from mhandling.options import Durations, Mode

#: the highest simulated/abstract makespan ratio of the expert
AGREEMENT_TARGET = 1.10
#: the environments measured by default (those with a scene, AssemblyChain left out: long)
DEFAULT_ENVS = (
    "TwoArmsTwoMobiles",
    "DualArmTable",
    "TwoArmsOneMobile",
    "Assembly",
    "SimpleFactory",
)


@dataclass(frozen=True)
class Agreement:
    """The expert's episodes of one environment and seed in abstract and simulated mode."""

    env: str
    seed: int
    mode: str  #: the simulated mode
    abstract: float | None  #: makespan in abstract mode (None: the episode did not finish)
    simulated: float | None  #: makespan in the simulated mode (None: not finished)
    end: str  #: how the simulated episode ended (``info["end"]``)

    @property
    def ratio(self) -> float | None:
        """Simulated over abstract makespan."""
        if self.abstract is None or self.simulated is None or self.abstract <= 0:
            return None
        return self.simulated / self.abstract


def expert_episode(
    env_id: str, mode: str, seed: int, durations: str = Durations.MOTION
) -> tuple[float | None, str, list[tuple[str, str, str, float, float]]]:
    """One episode of the expert in ``mode``: its makespan (None when it did not finish), how
    it ended and the arcs as the environment ran them, ``(object, source, target, start,
    end)``."""
    import gymnasium as gym

    import mhandling  # noqa: F401 (registers the ids)
    from mhandling.policies.expert import ExpertPolicy

    env: Any = gym.make(env_id, mode=mode, durations=durations).unwrapped
    try:
        expert = ExpertPolicy(env)
        env.reset(seed=seed)
        info: dict[str, Any] = {}
        while True:
            _, _, terminated, truncated, info = env.step(expert.action())
            if terminated or truncated:
                break
        tb = env.tables
        arcs = [
            (
                tb.en.objects[h.obj],
                str(tb.en.arcs[h.action][1]),
                str(tb.en.arcs[h.action][2]),
                float(h.start),
                float(h.end),
            )
            for h in env.core.history
        ]
        return info.get("makespan"), str(info.get("end")), arcs
    finally:
        env.close()


def agreement_one(env: str, seed: int, mode: str = Mode.KINEMATIC) -> Agreement:
    """The expert on ``mhandling/<env>-v0`` with motion durations, abstract and ``mode``."""
    env_id = f"mhandling/{env}-v0"
    abstract, _, _ = expert_episode(env_id, Mode.ABSTRACT, seed)
    simulated, end, _ = expert_episode(env_id, mode, seed)
    return Agreement(env, seed, mode, abstract, simulated, end)


def bench_agreement(
    envs: Sequence[str] = DEFAULT_ENVS,
    seeds: Sequence[int] = (0, 1, 2),
    mode: str = Mode.KINEMATIC,
    console: Console | None = None,
) -> list[Agreement]:
    """Run and print the benchmark (one episode after the other); return its rows."""
    rows = [agreement_one(e, s, mode) for e in envs for s in seeds]
    console = console or Console()
    console.print(agreement_table(rows))
    ratios = [r.ratio for r in rows]
    worst = max((x for x in ratios if x is not None), default=None)
    ok = worst is not None and None not in ratios and worst <= AGREEMENT_TARGET
    console.print(
        f"target: {mode}/abstract makespan of the expert at most {AGREEMENT_TARGET:.2f} "
        f"(worst {'-' if worst is None else f'{worst:.2f}'}): {'met' if ok else 'not met'}"
    )
    return rows


def agreement_table(rows: Sequence[Agreement]) -> Table:
    """The rows of :func:`bench_agreement` as a rich table."""
    mode = rows[0].mode if rows else Mode.KINEMATIC
    table = Table(title=f"the expert's makespan \\[s], motion durations: abstract vs {mode}")
    for col in ("env", "seed", "abstract", mode, "ratio", "end"):
        table.add_column(col, justify="left" if col in ("env", "end") else "right")
    for r in rows:
        table.add_row(
            r.env,
            str(r.seed),
            "-" if r.abstract is None else f"{r.abstract:.2f}",
            "-" if r.simulated is None else f"{r.simulated:.2f}",
            "-" if r.ratio is None else f"{r.ratio:.3f}",
            r.end,
        )
    return table
