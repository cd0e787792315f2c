"""Training runs of the RL baselines: ``mhandling train ALGO ENV``.

:func:`train` makes (or with ``resume`` continues) a run in ``<out>/<algo>/<Env>_<n>/``:
``config.yml``, ``model.zip``, ``checkpoints/``, ``curve.csv``, ``tb/`` and for ``bc``
``demos/``. Training is seeded, with seeds below
:data:`~mhandling.baselines.config.EVAL_SEED`; Torch runs on one thread. Layout and seeds:
docs/baselines.md#runs.
"""

from __future__ import annotations

import csv
import importlib.util
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from mhandling.baselines.config import (
    EVAL_SEED,
    BaselineConfig,
    algo_class,
    check_algo,
    env_key,
    load_config,
    read_run_config,
)
from mhandling.errors import RunError, TrainingInterrupted

CURVE_FIELDS = ("timesteps", "makespan", "success", "invalid", "decisions")
_CKPT = re.compile(r"model_(\d+)_steps\.zip$")


@dataclass(frozen=True)
class TrainResult:
    """The outcome of :func:`train`."""

    run: Path  #: the run folder
    model: Path  #: ``run/model.zip``
    timesteps: int  #: steps (updates for ``bc``) done in total
    seconds: float  #: wall time of this call


def latest_checkpoint(run: Path) -> tuple[Path, int] | None:
    """The newest checkpoint of a run folder and its step count, ``None`` without one."""
    found = [
        (int(m.group(1)), p)
        for p in (run / "checkpoints").glob("model_*_steps.zip")
        if (m := _CKPT.search(p.name))
    ]
    if not found:
        return None
    steps, path = max(found)
    return path, steps


def run_folders(out: Path, algo: str, env: str) -> list[Path]:
    """The runs of ``algo`` on ``env`` under ``out``, oldest first."""
    pattern = re.compile(re.escape(env_key(env)) + r"_(\d+)$")
    found = [
        (int(m.group(1)), p)
        for p in (out / algo).glob(f"{env_key(env)}_*")
        if p.is_dir() and (m := pattern.match(p.name))
    ]
    return [p for _, p in sorted(found)]


def _config_of_run(run: Path) -> BaselineConfig:
    data = read_run_config(run)
    fields = {k: data[k] for k in BaselineConfig.__dataclass_fields__ if k in data}
    return BaselineConfig(**fields)


def _make_vec_env(cfg: BaselineConfig, env_id: str, seed: int) -> Any:
    from stable_baselines3.common.env_util import make_vec_env

    from mhandling.policies.rollout import make_env

    return make_vec_env(lambda: make_env(env_id, **cfg.env_kwargs), n_envs=cfg.n_envs, seed=seed)


class _Callbacks:
    """The run's callbacks: progress bar, curve rows and checkpoints, as SB3 callbacks."""

    @staticmethod
    def make(
        run: Path, cfg: BaselineConfig, total: int, progress: Any, extra: Sequence[Any]
    ) -> Any:
        from stable_baselines3.common.callbacks import (
            BaseCallback,
            CallbackList,
            CheckpointCallback,
        )

        class Curve(BaseCallback):
            def _on_training_start(self) -> None:
                new = not (run / "curve.csv").exists()
                self._file = (run / "curve.csv").open("a", newline="")
                self._writer = csv.writer(self._file)
                if new:
                    self._writer.writerow(CURVE_FIELDS)
                n = self.training_env.num_envs
                self._invalid = [0] * n
                self._steps = [0] * n

            def _on_step(self) -> bool:
                for i, (done, info) in enumerate(
                    zip(self.locals["dones"], self.locals["infos"], strict=True)
                ):
                    self._invalid[i] += bool(info.get("invalid"))
                    self._steps[i] += 1
                    if done:
                        makespan = info.get("makespan")
                        self._writer.writerow(
                            (
                                self.num_timesteps,
                                "" if makespan is None else f"{makespan:.6f}",
                                int(makespan is not None),
                                self._invalid[i],
                                self._steps[i],
                            )
                        )
                        self._invalid[i] = self._steps[i] = 0
                        self._file.flush()
                if progress is not None:
                    progress(self.num_timesteps)
                return True

            def _on_training_end(self) -> None:
                self._file.close()

            def close(self) -> None:
                if hasattr(self, "_file"):
                    self._file.close()

        checkpoints = CheckpointCallback(
            max(cfg.checkpoint_freq // cfg.n_envs, 1),
            str(run / "checkpoints"),
            name_prefix="model",
            save_replay_buffer=cfg.algo == "dqn",
        )
        return CallbackList([Curve(), checkpoints, *extra])


def _save_checkpoint(model: Any, run: Path, steps: int, algo: str) -> Path:
    folder = run / "checkpoints"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"model_{steps}_steps.zip"
    model.save(str(path))
    if algo == "dqn" and getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(str(folder / f"model_replay_buffer_{steps}_steps.pkl"))
    return path


def train(
    algo: str,
    env_id: str,
    *,
    steps: int | None = None,
    seed: int = 0,
    out: str | Path = "runs",
    resume: bool = False,
    config_dir: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    callbacks: Sequence[Any] = (),
) -> TrainResult:
    """Train ``algo`` on ``env_id`` with the settings of ``<config_dir>/<algo>.yml``.

    Args:
        steps: Budget overriding the config's ``n_timesteps``.
        seed: Training seed (below :data:`EVAL_SEED`).
        out: Folder of the runs.
        resume: Continue the newest run instead of starting one.
        progress: ``progress(done, total)`` after every step (update for ``bc``).
        callbacks: Extra stable-baselines3 callbacks (not for ``bc``'s cloning stage).
    """
    import torch

    from mhandling.policies.rollout import make_env

    check_algo(algo)
    t0 = time.perf_counter()
    out = Path(out)
    torch.set_num_threads(1)
    probe = make_env(env_id)  # an unknown environment fails here, before any folder is made
    probe.close()
    if resume:
        runs = run_folders(out, algo, env_id)
        if not runs:
            raise RunError(f"{out / algo}: no run of {algo} on {env_key(env_id)} to resume")
        run = runs[-1]
        cfg = _config_of_run(run)
        seed = int(read_run_config(run).get("seed", seed))
    else:
        cfg = load_config(algo, env_id, config_dir)
    if steps is not None:
        if steps < 1:
            raise RunError(f"--steps must be at least 1, got {steps}")
        cfg = replace(cfg, n_timesteps=int(steps))
    extra_seeds = cfg.n_envs + int(cfg.hyperparameters.get("demo_episodes", 0) or 0)
    if not seed >= 0 or seed + extra_seeds > EVAL_SEED:
        raise RunError(
            f"--seed must be between 0 and {EVAL_SEED - extra_seeds} "
            f"(evaluation seeds start at {EVAL_SEED})"
        )
    if not resume:
        n = len(run_folders(out, algo, env_id))
        run = out / algo / f"{env_key(env_id)}_{n + 1}"
        while run.exists():
            n += 1
            run = out / algo / f"{env_key(env_id)}_{n + 1}"
        try:
            run.mkdir(parents=True)
        except OSError as exc:
            raise RunError(f"{run}: cannot create the run folder ({exc.strerror})") from None
    (run / "config.yml").write_text(
        yaml.safe_dump({**cfg.dump(), "env_id": env_id, "seed": seed}, sort_keys=False)
    )
    total = cfg.n_timesteps
    report = (lambda done: progress(done, total)) if progress is not None else None
    if algo == "bc":
        done = _train_bc(cfg, env_id, run, seed, resume, report)
    else:
        done = _train_rl(cfg, env_id, run, seed, resume, report, callbacks)
    return TrainResult(run, run / "model.zip", done, time.perf_counter() - t0)


def _tensorboard(run: Path) -> str | None:
    return str(run / "tb") if importlib.util.find_spec("tensorboard") is not None else None


def _learn(
    model: Any,
    cfg: BaselineConfig,
    run: Path,
    remaining: int,
    report: Any,
    extra: Sequence[Any],
    tb_name: str,
) -> None:
    """``model.learn`` for ``remaining`` more steps; on Ctrl-C save a checkpoint and raise
    :class:`TrainingInterrupted`."""
    cb = _Callbacks.make(run, cfg, cfg.n_timesteps, report, extra)
    try:
        model.learn(remaining, callback=cb, reset_num_timesteps=False, tb_log_name=tb_name)
    except KeyboardInterrupt:
        cb.callbacks[0].close()
        path = _save_checkpoint(model, run, model.num_timesteps, cfg.algo)
        raise TrainingInterrupted(
            f"training interrupted at {model.num_timesteps} steps; checkpoint {path}; "
            f"continue with: mhandling train {cfg.algo} {cfg.env} --resume"
        ) from None


def _new_model(
    cls: Any, cfg: BaselineConfig, vec: Any, seed: int, run: Path, hyper: dict[str, Any]
) -> Any:
    """A fresh model of ``cls`` with ``hyper``; settings it refuses raise :class:`RunError`."""
    try:
        return cls(
            cfg.policy,
            vec,
            policy_kwargs=cfg.policy_kwargs or None,
            seed=seed,
            device="cpu",
            verbose=0,
            tensorboard_log=_tensorboard(run),
            **hyper,
        )
    except (TypeError, ValueError, AssertionError) as exc:
        raise RunError(
            f"{cfg.source}: {cfg.env}: the settings do not make a {cfg.algo} model ({exc})"
        ) from None


def _train_rl(
    cfg: BaselineConfig,
    env_id: str,
    run: Path,
    seed: int,
    resume: bool,
    report: Any,
    extra: Sequence[Any],
) -> int:
    cls = algo_class(cfg.algo)
    vec = _make_vec_env(cfg, env_id, seed)
    try:
        ckpt = latest_checkpoint(run) if resume else None
        if ckpt is not None:
            model = cls.load(str(ckpt[0]), env=vec, device="cpu", tensorboard_log=_tensorboard(run))
            buffer = run / "checkpoints" / f"model_replay_buffer_{ckpt[1]}_steps.pkl"
            if cfg.algo == "dqn" and buffer.is_file():
                model.load_replay_buffer(str(buffer))
        elif resume and (run / "model.zip").is_file():
            model = cls.load(str(run / "model.zip"), env=vec, device="cpu")
        else:
            model = _new_model(cls, cfg, vec, seed, run, cfg.hyperparameters)
        remaining = cfg.n_timesteps - model.num_timesteps
        if remaining > 0:
            _learn(model, cfg, run, remaining, report, extra, cfg.algo)
        model.save(str(run / "model.zip"))
        return int(model.num_timesteps)
    finally:
        vec.close()


def _train_bc(
    cfg: BaselineConfig, env_id: str, run: Path, seed: int, resume: bool, report: Any
) -> int:
    from mhandling.baselines.bc import clone, load_demonstrations
    from mhandling.policies.rollout import write_rollouts

    hp = cfg.hyperparameters
    demos_dir = Path(hp["demos"]) if hp.get("demos") else run / "demos"
    if not hp.get("demos") and not (demos_dir / "metadata.json").is_file():
        write_rollouts(
            env_id,
            demos_dir,
            policy="expert",
            episodes=int(hp["demo_episodes"]),
            seed=seed,
            env_kwargs=cfg.env_kwargs,
        )
    demos = load_demonstrations(demos_dir)
    cls = algo_class("bc")
    finetune_cfg = replace(cfg, algo="maskable_ppo", n_timesteps=int(hp["finetune_timesteps"]))
    vec = _make_vec_env(cfg, env_id, seed)
    try:
        ckpt = latest_checkpoint(run) if resume else None
        start = 0
        if ckpt is not None:
            model = cls.load(str(ckpt[0]), env=vec, device="cpu")
            start = min(ckpt[1], cfg.n_timesteps)
        else:
            model = _new_model(cls, cfg, vec, seed, run, hp["finetune"])
        curve = (run / "bc_curve.csv").open("a", newline="")
        writer = csv.writer(curve)
        if start == 0:
            writer.writerow(("update", "loss", "accuracy"))
        state = {"update": start}

        def on_update(update: int, loss: float, accuracy: float) -> None:
            state["update"] = update
            writer.writerow((update, f"{loss:.6f}", f"{accuracy:.4f}"))
            if update % cfg.checkpoint_freq == 0 and update < cfg.n_timesteps:
                _save_checkpoint(model, run, update, "bc")
            if report is not None:
                report(update)

        try:
            clone(
                model,
                demos,
                updates=cfg.n_timesteps,
                batch_size=int(hp["batch_size"]),
                learning_rate=float(hp["learning_rate"]),
                seed=seed,
                start=start,
                on_update=on_update,
            )
        except KeyboardInterrupt:
            path = _save_checkpoint(model, run, state["update"], "bc")
            raise TrainingInterrupted(
                f"cloning interrupted at update {state['update']}; checkpoint {path}; "
                f"continue with: mhandling train bc {cfg.env} --resume"
            ) from None
        finally:
            curve.close()
        if finetune_cfg.n_timesteps > 0:
            model.num_timesteps = 0
            _learn(model, finetune_cfg, run, finetune_cfg.n_timesteps, None, (), "bc_finetune")
        model.save(str(run / "model.zip"))
        return cfg.n_timesteps
    finally:
        vec.close()
