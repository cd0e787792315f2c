"""``mhandling bench env``: how fast the handling environments step.

For each registered environment, in ``abstract`` mode on the unwrapped environment (no
Gymnasium checker wrappers): steps per second of a uniformly random policy over the allowed
actions (the mask computed at every step, the sampling included), and steps per second of the
expert (its planning at every reset included), with its mean makespan. ``kinematic`` decisions
per second are reported once that mode is available. Each figure runs for about ``seconds``
seconds of wall time on one core.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

#: Target of the issue: abstract steps per second of TwoArmsTwoMobiles-v0 on one core.
TARGET_STEPS = 20_000


@dataclass(frozen=True)
class EnvBench:
    """Figures of one environment."""

    env_id: str
    random_steps_per_s: float
    expert_steps_per_s: float
    expert_makespan: float
    kinematic: str


def _steps_per_second(env: Any, act: Any, seconds: float, seed: int) -> tuple[float, list[float]]:
    env.reset(seed=seed)
    makespans: list[float] = []
    steps = 0
    t0 = time.perf_counter()
    while True:
        _, _, terminated, truncated, info = env.step(act())
        steps += 1
        if terminated or truncated:
            if terminated:
                makespans.append(info["makespan"])
            if time.perf_counter() - t0 >= seconds:
                break
            env.reset()
    return steps / (time.perf_counter() - t0), makespans


def bench_one(env_id: str, seconds: float = 1.0, seed: int = 0) -> EnvBench:
    import gymnasium as gym

    from mhandling.env_errors import ModeUnavailableError
    from mhandling.expert import ExpertPolicy

    env: Any = gym.make(env_id).unwrapped
    rng = np.random.default_rng(seed)
    random_rate, _ = _steps_per_second(
        env, lambda: rng.choice(np.flatnonzero(env.action_masks())), seconds, seed
    )
    expert = ExpertPolicy(env)
    expert_rate, makespans = _steps_per_second(env, expert.action, seconds, seed)
    try:
        gym.make(env_id, mode="kinematic")
        kinematic = "available"
    except ModeUnavailableError:
        kinematic = "n/a yet"
    mean = float(np.mean(makespans)) if makespans else float("nan")
    return EnvBench(env_id, random_rate, expert_rate, mean, kinematic)


def bench_env(
    env_ids: list[str] | None = None,
    *,
    seconds: float = 1.0,
    seed: int = 0,
    console: Console | None = None,
) -> list[EnvBench]:
    """Run and print the benchmark; return its figures."""
    from mhandling.registration import env_ids as registered

    console = console or Console()
    table = Table(title="mhandling/<env>: abstract steps/s, one core, unwrapped")
    for col in ("env", "random/s", "expert/s", "makespan [s]", "kinematic/s"):
        table.add_column(col, justify="left" if col in ("env", "kinematic/s") else "right")
    out = []
    for env_id in env_ids or registered():
        r = bench_one(env_id, seconds, seed)
        out.append(r)
        table.add_row(
            r.env_id.removeprefix("mhandling/"),
            f"{r.random_steps_per_s:,.0f}",
            f"{r.expert_steps_per_s:,.0f}",
            f"{r.expert_makespan:.2f}",
            r.kinematic,
        )
    console.print(table)
    console.print(
        f"target: at least {TARGET_STEPS:,} abstract steps/s for mhandling/TwoArmsTwoMobiles-v0"
    )
    return out
