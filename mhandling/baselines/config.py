"""Baseline configurations in the style of rl-baselines3-zoo: one YAML per algorithm
(``baselines/<algo>.yml``), entries per environment with a ``default``; the algorithms
(:data:`ALGOS`) and their classes; :data:`EVAL_SEED`, below which training seeds stay.

:func:`load_config` resolves an environment's entry into a :class:`BaselineConfig`; an unknown
key or a bad value raises :class:`~mhandling.errors.BaselineConfigError` naming the file, the
entry and the key. Keys: docs/baselines.md#configs.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import yaml

from mhandling.errors import BaselineConfigError, RunError
from mhandling.io.checks import load_yaml, read_text
from mhandling.io.resources import data_dir

#: First seed of the evaluation episodes; training seeds must stay below it.
EVAL_SEED = 1_000_000

#: Algorithms that ``mhandling train`` knows, in the order of the comparison.
ALGOS = ("maskable_ppo", "ppo", "dqn", "bc")

#: Settings that are not hyperparameters of the algorithm's constructor.
META_KEYS = ("n_timesteps", "n_envs", "policy", "policy_kwargs", "env_kwargs", "checkpoint_freq")
#: Keys of ``bc.yml`` besides the meta keys.
BC_KEYS = (
    "demo_episodes",
    "demos",
    "batch_size",
    "learning_rate",
    "finetune_timesteps",
    "finetune",
)
#: Constructor arguments that the training sets itself.
RESERVED = (
    "self",
    "policy",
    "env",
    "tensorboard_log",
    "verbose",
    "seed",
    "device",
    "_init_setup_model",
)


@dataclass(frozen=True)
class BaselineConfig:
    """The resolved settings of one algorithm on one environment."""

    algo: str
    env: str  #: environment name as keyed in the YAML (namespace left out)
    n_timesteps: int
    n_envs: int = 1
    policy: str = "MlpPolicy"
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    checkpoint_freq: int = 10_000
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    source: str = ""  #: the YAML it came from

    def dump(self) -> dict[str, Any]:
        """The settings as written beside a run (``config.yml``)."""
        return {
            "algo": self.algo,
            "env": self.env,
            "n_timesteps": self.n_timesteps,
            "n_envs": self.n_envs,
            "policy": self.policy,
            "policy_kwargs": self.policy_kwargs,
            "env_kwargs": self.env_kwargs,
            "checkpoint_freq": self.checkpoint_freq,
            "hyperparameters": self.hyperparameters,
            "source": self.source,
        }


def algo_class(algo: str) -> Any:
    """The stable-baselines3 class of ``algo`` (``bc`` trains a MaskablePPO policy)."""
    check_algo(algo)
    if algo in ("maskable_ppo", "bc"):
        from sb3_contrib import MaskablePPO

        return MaskablePPO
    if algo == "ppo":
        from stable_baselines3 import PPO

        return PPO
    from stable_baselines3 import DQN

    return DQN


def check_algo(algo: str) -> None:
    if algo not in ALGOS:
        raise RunError(f"unknown algorithm {algo!r}; choose one of {', '.join(ALGOS)}")


def env_key(env_id: str) -> str:
    """The YAML key of an environment id: ``mhandling/X-v0`` and ``mhandling:X-v0`` -> ``X-v0``."""
    for prefix in ("mhandling/", "mhandling:"):
        env_id = env_id.removeprefix(prefix)
    return env_id


def config_path(algo: str, folder: str | Path | None = None) -> Path:
    """``<folder>/<algo>.yml``; the bundled ``baselines/`` folder by default."""
    check_algo(algo)
    return (
        Path(folder) / f"{algo}.yml"
        if folder is not None
        else data_dir("baselines") / f"{algo}.yml"
    )


def load_config(algo: str, env_id: str, folder: str | Path | None = None) -> BaselineConfig:
    """The settings of ``algo`` for ``env_id`` from ``<folder>/<algo>.yml``."""
    path = config_path(algo, folder)
    source = str(path)
    # plain YAML: the bundled configs share their settings through anchors and merge keys,
    # more than the scenario reader's limit of aliases allows
    try:
        data = yaml.safe_load(read_text(path, BaselineConfigError))
    except yaml.YAMLError as exc:
        raise BaselineConfigError(source, "", f"not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise BaselineConfigError(source, "", "expected a mapping of environment names")
    key = env_key(env_id)
    entry_name = key if key in data else "default"
    if entry_name not in data:
        raise BaselineConfigError(
            source, key, f"no entry and no 'default'; entries: {', '.join(map(str, data))}"
        )
    return parse_entry(algo, key, data[entry_name], source, entry_name)


def _number(
    source: str, where: str, value: Any, *, integer: bool = False, low: float = 0.0
) -> None:
    kinds: tuple[type, ...] = (int,) if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kinds):
        kind = "an integer" if integer else "a number"
        raise BaselineConfigError(source, where, f"must be {kind}, got {value!r}")
    number = float(cast(float, value))
    if not math.isfinite(number) or number < low:
        raise BaselineConfigError(source, where, f"must be at least {low:g}, got {value!r}")


def _mapping(source: str, where: str, value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise BaselineConfigError(source, where, f"must be a mapping, got {value!r}")
    return dict(value)


def _check_hyperparameter(source: str, where: str, value: Any, default: Any) -> None:
    """A hyperparameter whose default is a number must be a non-negative number."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise BaselineConfigError(source, where, f"must be true or false, got {value!r}")
    elif isinstance(default, int | float) and not callable(value):
        if isinstance(value, str):
            raise BaselineConfigError(source, where, f"must be a number, got {value!r}")
        if value is not None and not isinstance(value, list):
            _number(
                source, where, value, integer=isinstance(default, int) and isinstance(value, int)
            )


def _layers(value: Any) -> bool:
    """Whether ``value`` is a non-empty list of positive layer sizes."""
    return (
        isinstance(value, list)
        and bool(value)
        and all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in value)
    )


def parse_entry(
    algo: str, key: str, entry: Any, source: str, entry_name: str | None = None
) -> BaselineConfig:
    """Check one YAML entry and resolve it into a :class:`BaselineConfig`."""
    name = entry_name or key
    if not isinstance(entry, dict):
        raise BaselineConfigError(source, name, f"must be a mapping of settings, got {entry!r}")
    entry = dict(entry)
    if algo == "bc":
        allowed: dict[str, Any] = {
            "demo_episodes": 20,
            "demos": None,
            "batch_size": 256,
            "learning_rate": 1e-3,
            "finetune_timesteps": 0,
            "finetune": None,
        }
    else:
        params = inspect.signature(algo_class(algo).__init__).parameters
        allowed = {
            p: (None if v.default is inspect.Parameter.empty else v.default)
            for p, v in params.items()
            if p not in RESERVED and p != "policy_kwargs"
        }
    unknown = [k for k in entry if k not in META_KEYS and k not in allowed]
    if unknown:
        valid = ", ".join([*META_KEYS, *allowed])
        raise BaselineConfigError(
            source, f"{name}: {unknown[0]}", f"unknown key; valid keys: {valid}"
        )
    if "n_timesteps" not in entry:
        raise BaselineConfigError(source, name, "n_timesteps is missing")
    _number(source, f"{name}: n_timesteps", entry["n_timesteps"], integer=True, low=1)
    for k in ("n_envs", "checkpoint_freq"):
        if k in entry:
            _number(source, f"{name}: {k}", entry[k], integer=True, low=1)
    policy = entry.get("policy", "MlpPolicy")
    if policy != "MlpPolicy":
        raise BaselineConfigError(
            source, f"{name}: policy", f"only MlpPolicy is supported, got {policy!r}"
        )
    policy_kwargs = _mapping(source, f"{name}: policy_kwargs", entry.get("policy_kwargs"))
    arch = policy_kwargs.get("net_arch")
    if (
        arch is not None
        and not _layers(arch)
        and not (
            isinstance(arch, dict)
            and set(arch) <= {"pi", "vf", "qf"}
            and all(map(_layers, arch.values()))
        )
    ):
        raise BaselineConfigError(
            source,
            f"{name}: policy_kwargs: net_arch",
            f"must be a list of layer sizes, got {arch!r}",
        )
    env_kwargs = _mapping(source, f"{name}: env_kwargs", entry.get("env_kwargs"))
    hyper = {k: v for k, v in entry.items() if k not in META_KEYS}
    for k, v in hyper.items():
        _check_hyperparameter(source, f"{name}: {k}", v, allowed[k])
    if algo == "bc":
        for k in ("demo_episodes", "batch_size"):
            if k in hyper:
                _number(source, f"{name}: {k}", hyper[k], integer=True, low=1)
        if "finetune_timesteps" in hyper:
            _number(
                source, f"{name}: finetune_timesteps", hyper["finetune_timesteps"], integer=True
            )
        if hyper.get("demos") is not None and not isinstance(hyper["demos"], str):
            raise BaselineConfigError(source, f"{name}: demos", "must be a folder path")
        finetune = _mapping(source, f"{name}: finetune", hyper.get("finetune"))
        inner = parse_entry(
            "maskable_ppo", key, {"n_timesteps": 1, **finetune}, source, f"{name}: finetune"
        )
        hyper["finetune"] = inner.hyperparameters
        hyper = {**allowed, **hyper}
    return BaselineConfig(
        algo=algo,
        env=key,
        n_timesteps=int(entry["n_timesteps"]),
        n_envs=int(entry.get("n_envs", 1)),
        policy=policy,
        policy_kwargs=policy_kwargs,
        env_kwargs=env_kwargs,
        checkpoint_freq=int(entry.get("checkpoint_freq", 10_000)),
        hyperparameters=hyper,
        source=source,
    )


def read_run_config(run: str | Path) -> dict[str, Any]:
    """The ``config.yml`` that ``mhandling train`` writes into a run (or policy) folder, read
    with the package's validated YAML reader (:func:`mhandling.io.checks.load_yaml`).

    Raises:
        BaselineConfigError: The file cannot be read, is not YAML or is not a mapping.
    """
    path = Path(run) / "config.yml"
    data = load_yaml(path, BaselineConfigError)
    if not isinstance(data, dict):
        raise BaselineConfigError(str(path), "", "expected a mapping of settings")
    return data
