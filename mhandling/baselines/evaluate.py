"""Evaluation of a policy over a fixed set of episodes: :func:`evaluate` and its figures
(:class:`Evaluation`).

Episode ``k`` is reset with seed ``EVAL_SEED + seed + k``
(:data:`~mhandling.baselines.config.EVAL_SEED`). Figures: makespan [s] of the successful
episodes (mean, population standard deviation, range), success rate, invalid-action rate,
decisions per second, and per episode how it ended. See docs/baselines.md#evaluation.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mhandling.baselines.config import EVAL_SEED, read_run_config
from mhandling.errors import RunError
from mhandling.io import jsonout
from mhandling.options import PolicyName


@dataclass(frozen=True)
class Evaluation:
    """What :func:`evaluate` measured (the JSON of ``mhandling evaluate --json``)."""

    policy: str
    env: str
    mode: str
    episodes: int
    seed: int  #: first evaluation seed
    makespan_mean: float | None  #: [s], successful episodes only
    makespan_std: float | None  #: [s]
    makespan_min: float | None
    makespan_max: float | None
    success_rate: float
    invalid_action_rate: float
    decisions_per_second: float
    decisions: int
    makespans: tuple[float | None, ...]  #: per episode, ``None`` when it did not finish
    ends: tuple[str, ...] = ()  #: per episode, its ``info["end"]``
    failures: tuple[str | None, ...] = ()  #: per episode, its ``info.get("failure")``

    @property
    def failure(self) -> str | None:
        """Why no episode finished, one line (:func:`~mhandling.envs.handling.no_episode_finished`);
        None when one did."""
        from mhandling.envs.handling import no_episode_finished

        if self.success_rate > 0:
            return None
        return no_episode_finished(self.ends, self.failures)

    def dump(self) -> dict[str, Any]:
        data = asdict(self)
        for key in ("makespans", "ends", "failures"):
            data[key] = list(data[key])
        return data

    def write(self, path: str | Path) -> None:
        jsonout.write(path, self.dump())


def evaluate(
    policy: str | Path,
    env_id: str,
    *,
    episodes: int = 10,
    seed: int = 0,
    mode: str = "abstract",
    env_kwargs: dict[str, Any] | None = None,
) -> Evaluation:
    """Run ``policy`` (a name or a saved policy, :func:`~mhandling.baselines.policies.make_policy`)
    for ``episodes`` episodes of ``env_id`` from seed ``EVAL_SEED + seed``."""
    from mhandling.baselines.policies import find_saved, make_policy
    from mhandling.envs.handling import episode_end
    from mhandling.policies.rollout import make_env

    if episodes < 1:
        raise RunError(f"episodes must be at least 1, got {episodes}")
    kwargs = dict(env_kwargs or {})
    if str(policy) not in tuple(PolicyName):
        saved = find_saved(policy)
        kwargs = {
            **read_run_config(saved.folder).get("env_kwargs", {}),
            **kwargs,
        }
    if mode != "abstract":
        kwargs["mode"] = mode
    env = make_env(env_id, **kwargs)
    try:
        import torch

        torch.set_num_threads(1)
        first = EVAL_SEED + seed
        act = make_policy(policy, env, first)
        makespans: list[float | None] = []
        ends: list[tuple[str, str | None]] = []
        decisions = invalid = 0
        elapsed = 0.0
        for k in range(episodes):
            obs, info = env.reset(seed=first + k)
            done = False
            t0 = time.perf_counter()
            while not done:
                obs, _, terminated, truncated, info = env.step(act(obs))
                decisions += 1
                invalid += bool(info["invalid"])
                done = terminated or truncated
            elapsed += time.perf_counter() - t0
            makespans.append(float(info["makespan"]) if terminated else None)
            ends.append(episode_end(info))
        done_ms = np.array([m for m in makespans if m is not None], dtype=float)
        name = env.spec.id if env.spec is not None else env_id
    finally:
        env.close()
    have = done_ms.size > 0
    return Evaluation(
        policy=str(policy),
        env=name,
        mode=mode,
        episodes=episodes,
        seed=first,
        makespan_mean=float(done_ms.mean()) if have else None,
        makespan_std=float(done_ms.std()) if have else None,
        makespan_min=float(done_ms.min()) if have else None,
        makespan_max=float(done_ms.max()) if have else None,
        success_rate=done_ms.size / episodes,
        invalid_action_rate=invalid / max(decisions, 1),
        decisions_per_second=decisions / elapsed if elapsed > 0 else float("inf"),
        decisions=decisions,
        makespans=tuple(makespans),
        ends=tuple(end for end, _ in ends),
        failures=tuple(failure for _, failure in ends),
    )
