"""Write seeded episodes of every registered environment, for comparing the environments
before and after a change (``scripts/compare_outputs.py`` compares the folders as JSON).

Usage: ``python scripts/env_outputs.py OUT_DIR``, run from the checkout to measure with it
first on ``PYTHONPATH``. For every ``mhandling/<Name>-v0`` in abstract mode, and for two of
them in kinematic mode, one episode each of the expert, the random and the greedy policy (seed
7): observations, masks, actions, rewards, how it ended and the final info. Also: an episode
whose environment is pickled and restored every third step, an id without its namespace with
keyword arguments, ``RandomFactory-v0`` with its own arguments, and hashes of six rendered
frames of a schematic and of a scene. About a minute.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import pickle
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

Act = Callable[[Any], int]
KINEMATIC = ("mhandling/TwoArmsTwoMobiles-v0", "mhandling/DualArmTable-v0")


def _plain(x: Any) -> Any:
    """``x`` with numpy values as JSON values."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    return x


def _episode(env: gym.Env[Any, Any], act: Act, seed: int) -> dict[str, Any]:
    obs, info = env.reset(seed=seed)
    out: dict[str, Any] = {"reset_info": _plain(info), "obs": [_plain(obs)], "masks": []}
    out.update(actions=[], rewards=[])
    terminated = truncated = False
    while not (terminated or truncated):
        out["masks"].append(np.flatnonzero(env.unwrapped.action_masks()).tolist())  # type: ignore[attr-defined]
        a = act(obs)
        obs, reward, terminated, truncated, info = env.step(a)
        out["obs"].append(_plain(obs))
        out["actions"].append(int(a))
        out["rewards"].append(float(reward))
    out.update(terminated=bool(terminated), truncated=bool(truncated), final_info=_plain(info))
    return out


def _pickled(env_id: str, seed: int) -> dict[str, Any]:
    """Random allowed actions; the environment is pickled and restored every third step."""
    env: gym.Env[Any, Any] = gym.make(env_id)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    out: dict[str, Any] = {"obs": [_plain(obs)], "actions": [], "rewards": []}
    terminated = truncated = False
    info: dict[str, Any] = {}
    n = 0
    while not (terminated or truncated):
        if n % 3 == 2:
            env = pickle.loads(pickle.dumps(env))
        a = int(rng.choice(np.flatnonzero(env.unwrapped.action_masks())))  # type: ignore[attr-defined]
        obs, reward, terminated, truncated, info = env.step(a)
        out["obs"].append(_plain(obs))
        out["actions"].append(a)
        out["rewards"].append(float(reward))
        n += 1
    out.update(terminated=bool(terminated), truncated=bool(truncated), final_info=_plain(info))
    env.close()
    return out


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    warnings.simplefilter("ignore", DeprecationWarning)
    importlib.import_module("mhandling")  # registers the environments
    try:
        policy_fn = importlib.import_module("mhandling.policies.rollout").policy_fn
    except ImportError:  # release 0.1
        policy_fn = importlib.import_module("mhandling.rollout").policy_fn
    make_policy = importlib.import_module("mhandling.baselines.policies").make_policy

    def policy(name: str, env: gym.Env[Any, Any], seed: int) -> Act:
        if name == "greedy":
            return make_policy("greedy", env, seed)  # type: ignore[no-any-return]
        return policy_fn(name, env, seed)  # type: ignore[no-any-return]

    ids = sorted(k for k in gym.registry if k.startswith("mhandling/") and k.endswith("-v0"))
    result: dict[str, Any] = {"ids": ids}
    runs = [(i, "abstract") for i in ids] + [(i, "kinematic") for i in KINEMATIC]
    for env_id, mode in runs:
        for name in ("expert", "random", "greedy"):
            env = gym.make(env_id, mode=mode)
            result[f"{env_id}|{mode}|{name}"] = _episode(env, policy(name, env, 7), 7)
            env.close()
        if mode == "abstract":
            result[f"{env_id}|pickle"] = _pickled(env_id, 11)
    env = gym.make(
        "mhandling:TwoArmsTwoMobiles-v0",
        delivery_bonus=3.0,
        invalid_penalty=0.5,
        max_steps=30,
        time_limit=500.0,
    )
    result["unnamespaced"] = _episode(env, policy("random", env, 3), 3)
    env = gym.make("mhandling/RandomFactory-v0", n_arms=3, n_mobiles=2, n_objects=4)
    result["random_factory_args"] = _episode(env, policy("expert", env, 5), 5)
    for env_id in ("mhandling/RandomFactory-v0", "mhandling/TwoArmsTwoMobiles-v0"):
        env = gym.make(env_id, render_mode="rgb_array", width=160, height=120)
        env.reset(seed=2)
        act = policy("expert", env, 2)
        frames = []
        for _ in range(6):
            env.step(act(None))
            frames.append(hashlib.sha256(np.asarray(env.render()).tobytes()).hexdigest())
        result[f"render|{env_id}"] = frames
        env.close()
    (out / "envs.episodes.json").write_text(json.dumps(result, sort_keys=True))
    print(f"{len(result) - 1} entries written to {out / 'envs.episodes.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
