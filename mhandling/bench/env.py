"""Environment benchmark (``mhandling bench env``): how fast the handling environments step.

Per registered environment, unwrapped: abstract steps per second of a random masked policy and
of the expert (its planning at every reset included, with its mean makespan), and in kinematic
mode the arcs the expert starts per second of wall time and how that episode went. Each figure
runs for about ``seconds`` of wall time (the kinematic one up to five times that) on one core.
See docs/benchmarks.md.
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
    kinematic_arcs_per_s: float | None
    kinematic: str  #: outcome of the kinematic episode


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

    from mhandling.errors import ModeUnavailableError
    from mhandling.policies.expert import ExpertPolicy

    env: Any = gym.make(env_id).unwrapped
    rng = np.random.default_rng(seed)
    random_rate, _ = _steps_per_second(
        env, lambda: rng.choice(np.flatnonzero(env.action_masks())), seconds, seed
    )
    expert = ExpertPolicy(env)
    expert_rate, makespans = _steps_per_second(env, expert.action, seconds, seed)
    mean = float(np.mean(makespans)) if makespans else float("nan")
    try:
        kin: Any = gym.make(env_id, mode="kinematic").unwrapped
    except ModeUnavailableError:
        return EnvBench(env_id, random_rate, expert_rate, mean, None, "no scene")
    kin_expert = ExpertPolicy(kin)
    t0 = time.perf_counter()
    kin.reset(seed=seed)
    info: dict[str, Any] = {}
    while time.perf_counter() - t0 < 5 * seconds or not kin.core.history:
        _, _, terminated, truncated, info = kin.step(kin_expert.action())
        if terminated or truncated:
            break
    rate = len(kin.core.history) / (time.perf_counter() - t0)
    n = len(kin.enumeration.objects)
    if "makespan" in info:
        outcome = f"done, {info['makespan']:.1f} s"
    else:
        outcome = f"stopped at {kin.core.t:.1f} s, {int(kin.core.delivered.sum())}/{n}"
    kin.close()
    return EnvBench(env_id, random_rate, expert_rate, mean, rate, outcome)


def env_ids_of(names: list[str]) -> list[str]:
    """The registered id of each environment name (``mhandling/`` optional) or scenario, as
    :func:`mhandling.policies.rollout.make_env` makes it."""
    from mhandling.policies.rollout import make_env

    ids = []
    for name in names:
        made = make_env(name)
        ids.append(made.spec.id if made.spec is not None else name)
        made.close()
    return ids


def bench_env(
    env_ids: list[str] | None = None,
    *,
    seconds: float = 1.0,
    seed: int = 0,
    console: Console | None = None,
) -> list[EnvBench]:
    """Run and print the benchmark; return its figures."""
    from mhandling.envs.registration import env_ids as registered

    out = [bench_one(env_id, seconds, seed) for env_id in env_ids or registered()]
    console = console or Console()
    console.print(env_table(out))
    console.print(
        f"target: at least {TARGET_STEPS:,} abstract steps/s for mhandling/TwoArmsTwoMobiles-v0"
    )
    return out


def env_table(rows: list[EnvBench]) -> Table:
    """The figures of :func:`bench_env` as a rich table."""
    table = Table(title="mhandling/<env>: steps (decisions) per second, one core, unwrapped")
    for col in ("env", "random/s", "expert/s", "makespan [s]", "kin. arcs/s", "kinematic"):
        table.add_column(col, justify="left" if col in ("env", "kinematic") else "right")
    for r in rows:
        table.add_row(
            r.env_id.removeprefix("mhandling/"),
            f"{r.random_steps_per_s:,.0f}",
            f"{r.expert_steps_per_s:,.0f}",
            f"{r.expert_makespan:.2f}",
            "-" if r.kinematic_arcs_per_s is None else f"{r.kinematic_arcs_per_s:,.0f}",
            r.kinematic,
        )
    return table
