"""``mhandling bench env``: how fast the handling environments step.

For each registered environment, in ``abstract`` mode on the unwrapped environment (no
Gymnasium checker wrappers): steps per second of a uniformly random policy over the allowed
actions (the mask computed at every step, the sampling included), and steps per second of the
expert (its planning at every reset included), with its mean makespan. In ``kinematic`` mode:
arcs that the expert started per second of wall time (each one's motions planned with OMPL
and run in MuJoCo; the scene built once beforehand, the expert's planning with the kinematic
check at reset included), and how the episode went (``done`` with its executed makespan, or
where it stopped: truncated, or out of wall time); environments without a scene have none.
Each figure runs for about ``seconds`` seconds of wall time (the kinematic one up to five
times that) on one core.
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


def bench_env(
    env_ids: list[str] | None = None,
    *,
    seconds: float = 1.0,
    seed: int = 0,
    console: Console | None = None,
) -> list[EnvBench]:
    """Run and print the benchmark; return its figures."""
    from mhandling.envs.registration import env_ids as registered

    console = console or Console()
    table = Table(title="mhandling/<env>: steps (decisions) per second, one core, unwrapped")
    for col in ("env", "random/s", "expert/s", "makespan [s]", "kin. arcs/s", "kinematic"):
        table.add_column(col, justify="left" if col in ("env", "kinematic") else "right")
    out = []
    for env_id in env_ids or registered():
        r = bench_one(env_id, seconds, seed)
        out.append(r)
        table.add_row(
            r.env_id.removeprefix("mhandling/"),
            f"{r.random_steps_per_s:,.0f}",
            f"{r.expert_steps_per_s:,.0f}",
            f"{r.expert_makespan:.2f}",
            "-" if r.kinematic_arcs_per_s is None else f"{r.kinematic_arcs_per_s:,.0f}",
            r.kinematic,
        )
    console.print(table)
    console.print(
        f"target: at least {TARGET_STEPS:,} abstract steps/s for mhandling/TwoArmsTwoMobiles-v0"
    )
    return out
