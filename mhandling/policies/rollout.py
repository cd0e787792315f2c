"""Demonstrations: episodes of a policy (``expert`` or ``random``) in a handling environment.

:func:`write_rollouts` records them into a folder of format ``mhandling-demos/1``
(``metadata.json`` and one ``episode_NNNN.npz`` per episode) and :func:`load_episodes` reads
them back as :class:`Episode`; :func:`make_env` makes the environment of an id or scenario
name. Format: docs/formats.md#demonstrations-mhandling-demos1.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from mhandling.errors import EnvConfigError
from mhandling.io import jsonout
from mhandling.options import ROLLOUT_POLICIES

DEMO_FORMAT = "mhandling-demos/1"


@dataclass(frozen=True)
class Episode:
    """One recorded episode: ``observations`` (``T + 1`` x obs, the last one included),
    ``actions`` (``T``), ``action_masks`` (``T`` x n_actions, each seen before its action) and
    ``rewards`` (``T``), as in docs/formats.md#demonstrations-mhandling-demos1."""

    observations: np.ndarray
    actions: np.ndarray
    action_masks: np.ndarray
    rewards: np.ndarray
    terminated: bool
    truncated: bool
    makespan: float | None
    end: str | None = None  #: the last step's ``info["end"]`` (None: not recorded)
    failure: str | None = None  #: the last step's ``info.get("failure")``

    @property
    def steps(self) -> int:
        return len(self.actions)


def make_env(env_id: str, **kwargs: Any) -> gym.Env[Any, Any]:
    """``gymnasium.make`` of a registered id (``mhandling/`` may be left out) or, for a name
    that is not registered, a :class:`~mhandling.envs.handling.HandlingEnv` of that scenario."""
    import mhandling  # noqa: F401  (registers the environments)
    from mhandling.envs.handling import HandlingEnv

    full = env_id if "/" in env_id or ":" in env_id else f"mhandling/{env_id}"
    if full in gym.registry:
        return gym.make(full, **kwargs)
    if env_id.endswith("-v0"):
        known = ", ".join(k for k in gym.registry if k.startswith("mhandling/"))
        raise EnvConfigError(f"unknown environment {env_id!r}; registered: {known}")
    return HandlingEnv(env_id, **kwargs)


def policy_fn(name: str, env: gym.Env[Any, Any], seed: int) -> Callable[[np.ndarray], int]:
    """The action function of policy ``name``: ``expert`` or ``random`` (uniform over the
    allowed actions, seeded)."""
    if name == "expert":
        from mhandling.policies.expert import ExpertPolicy

        expert = ExpertPolicy(env)
        return lambda obs: expert.action()
    if name == "random":
        from mhandling.policies.random import RandomPolicy

        uniform = RandomPolicy(env, seed)
        return lambda obs: uniform.action()
    raise EnvConfigError(f"unknown policy {name!r}; choose one of {', '.join(ROLLOUT_POLICIES)}")


def run_episode(
    env: gym.Env[Any, Any], act: Callable[[np.ndarray], int], seed: int | None
) -> Episode:
    """Run one episode from ``env.reset(seed=seed)``, recording what it saw and did."""
    from mhandling.envs.handling import episode_end

    base: Any = env.unwrapped
    obs, info = env.reset(seed=seed)
    observations, actions, masks, rewards = [obs], [], [], []
    terminated = truncated = False
    while not (terminated or truncated):
        masks.append(base.action_masks())
        action = act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        actions.append(action)
        rewards.append(float(reward))
    return Episode(
        np.asarray(observations, dtype=np.float32),
        np.asarray(actions, dtype=np.int64),
        np.asarray(masks, dtype=bool).reshape(len(actions), base.n_actions),
        np.asarray(rewards, dtype=np.float32),
        bool(terminated),
        bool(truncated),
        info.get("makespan"),
        *episode_end(info),
    )


def write_rollouts(
    env_id: str,
    out: str | Path,
    *,
    policy: str = "expert",
    episodes: int = 1,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    progress: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Record ``episodes`` episodes of ``policy`` in ``env_id`` into folder ``out``; return
    the metadata written to ``out/metadata.json``. ``progress(k)`` runs after episode ``k``."""
    if episodes < 1:
        raise EnvConfigError(f"episodes must be at least 1, got {episodes}")
    kwargs = dict(env_kwargs or {})
    env = make_env(env_id, **kwargs)
    try:
        base: Any = env.unwrapped
        act = policy_fn(policy, env, seed)
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        meta: dict[str, Any] = {
            "format": DEMO_FORMAT,
            "env_id": env.spec.id if env.spec is not None else env_id,
            "env_kwargs": kwargs,
            "policy": policy,
            "seed": seed,
            "observation_space": repr(env.observation_space),
            "action_space": repr(env.action_space),
            "n_actions": int(base.n_actions),
            "wait_action": int(base.wait_action),
            "episodes": [],
        }
        for k in range(episodes):
            ep = run_episode(env, act, seed + k)
            name = f"episode_{k:04d}.npz"
            np.savez_compressed(
                folder / name,
                observations=ep.observations,
                actions=ep.actions,
                action_masks=ep.action_masks,
                rewards=ep.rewards,
                terminated=np.bool_(ep.terminated),
                truncated=np.bool_(ep.truncated),
            )
            meta["episodes"].append(
                {
                    "file": name,
                    "seed": seed + k,
                    "steps": ep.steps,
                    "return": float(ep.rewards.sum()),
                    "terminated": ep.terminated,
                    "truncated": ep.truncated,
                    "makespan": ep.makespan,
                    "end": ep.end,
                    "failure": ep.failure,
                }
            )
            if progress is not None:
                progress(k)
        jsonout.write(folder / "metadata.json", meta)
        return meta
    finally:
        env.close()


def unfinished(meta: dict[str, Any]) -> str | None:
    """Why no episode of a demonstration folder's ``metadata.json`` finished, one line
    (:func:`~mhandling.envs.handling.no_episode_finished`); None when one did."""
    from mhandling.envs.handling import no_episode_finished

    eps = meta["episodes"]
    return no_episode_finished([e["end"] for e in eps], [e["failure"] for e in eps])


def load_episodes(folder: str | Path) -> Iterator[Episode]:
    """The episodes of a demonstration folder, in order."""
    folder = Path(folder)
    meta = json.loads((folder / "metadata.json").read_text())
    if meta.get("format") != DEMO_FORMAT:
        raise EnvConfigError(f"{folder}: not a {DEMO_FORMAT} folder")
    for entry in meta["episodes"]:
        with np.load(folder / entry["file"]) as data:
            yield Episode(
                data["observations"],
                data["actions"],
                data["action_masks"],
                data["rewards"],
                bool(data["terminated"]),
                bool(data["truncated"]),
                entry["makespan"],
                entry.get("end"),
                entry.get("failure"),
            )
