"""The planner as expert policy, demonstrations, MaskablePPO and the environment benchmark."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from typer.testing import CliRunner

import mhandling
from mhandling.cli.app import app
from mhandling.envs.handling import RandomFactoryEnv
from mhandling.envs.registration import env_ids
from mhandling.plans.plan import Status
from mhandling.policies.rollout import load_episodes, write_rollouts
from tests.test_env import deadlock_domain, domain_envs, expert_episode

ENV_IDS = env_ids()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_expert_finishes_with_the_plan_makespan(env_id: str) -> None:
    env = gym.make(env_id)
    info, total, _, expert = expert_episode(env)
    assert expert.plan is not None and all(o.status is Status.PLANNED for o in expert.plan.objects)
    assert info["makespan"] == expert.plan.makespan
    assert info["delivered"] == len(env.unwrapped.domain.objects)
    bonus = env.unwrapped.delivery_bonus
    assert total == pytest.approx(bonus * info["delivered"] - info["makespan"])


@pytest.mark.parametrize(
    ("n_arms", "n_mobiles", "n_objects"), [(1, 0, 2), (2, 1, 3), (3, 2, 6), (4, 3, 10)]
)
def test_expert_on_random_factories(n_arms: int, n_mobiles: int, n_objects: int) -> None:
    env = RandomFactoryEnv(n_arms, n_mobiles, n_objects)
    makespans = set()
    for seed in range(5):
        info, _, _, expert = expert_episode(env, seed)
        assert expert.plan is not None
        assert info["makespan"] == expert.plan.makespan
        makespans.add(info["makespan"])
    assert len(makespans) > 1  # the factories differ from seed to seed


@pytest.mark.parametrize("planner", ["sipp", "paper"])
def test_expert_on_arbitrary_domains(planner: str, tmp_path) -> None:
    """Release times, tables of capacity two and three, movable end-effectors of capacity two."""
    checked = 0
    for seed, _, env in domain_envs(tmp_path, range(30), planner=planner):
        env.reset(seed=0)
        plan = mhandling.ExpertPolicy(env).replan()
        if any(o.status is not Status.PLANNED for o in plan.objects):
            continue  # a skipped object can never be delivered
        info, _, _, expert = expert_episode(env)
        assert info["makespan"] == expert.plan.makespan, seed
        checked += 1
    assert checked >= 15


def test_predict_is_shaped_like_a_stable_baselines3_policy() -> None:
    env = gym.make("mhandling/TwoArmsTwoMobiles-v0")
    obs, _ = env.reset(seed=0)
    expert = mhandling.ExpertPolicy(env)
    action, state = expert.predict(obs, state="s", episode_start=np.array([True]))
    assert isinstance(action, np.ndarray) and action.dtype == np.int64 and action.shape == ()
    assert env.action_space.contains(action) and state == "s"
    # a new episode is planned again
    expert_episode(env)
    env.reset(seed=1)
    first = expert.plan
    expert.predict(obs)
    assert expert.plan is not first


def test_rollouts_are_written_and_read_back(tmp_path) -> None:
    meta = write_rollouts("TwoArmsOneMobile-v0", tmp_path, episodes=2, seed=4)
    assert json.loads((tmp_path / "metadata.json").read_text()) == meta
    assert (
        meta["format"] == "mhandling-demos/1" and meta["env_id"] == "mhandling/TwoArmsOneMobile-v0"
    )
    episodes = list(load_episodes(tmp_path))
    assert len(episodes) == 2
    for ep, entry in zip(episodes, meta["episodes"], strict=True):
        assert ep.terminated and not ep.truncated and ep.makespan == 37.0
        assert (ep.end, ep.failure) == ("delivered", None) == (entry["end"], entry["failure"])
        assert ep.observations.shape == (ep.steps + 1, meta_obs_dim(meta))
        assert ep.action_masks.shape == (ep.steps, meta["n_actions"])
        assert ep.action_masks[np.arange(ep.steps), ep.actions].all()
        assert float(ep.rewards.sum()) == pytest.approx(entry["return"])
    # the recorded actions replay to the same observations
    env = gym.make("mhandling/TwoArmsOneMobile-v0")
    obs, _ = env.reset(seed=4)
    for k, a in enumerate(episodes[0].actions):
        assert np.array_equal(obs, episodes[0].observations[k])
        obs, *_ = env.step(int(a))


def meta_obs_dim(meta: dict) -> int:
    return gym.make(meta["env_id"]).observation_space.shape[0]


def test_rollout_command(tmp_path) -> None:
    runner = CliRunner()
    out = tmp_path / "demos"
    result = runner.invoke(
        app,
        ["rollout", "RandomFactory-v0", "--policy", "expert", "--episodes", "3", "--out", str(out)],
    )
    assert result.exit_code == 0, result.output  # (random finishes few: it would exit 1)
    assert "3 episodes of mhandling/RandomFactory-v0 (expert)" in result.output
    assert ": 3 finished" in " ".join(result.output.split())
    assert len(list(out.glob("episode_*.npz"))) == 3


def test_rollout_command_exits_1_with_the_reason_when_no_episode_finished(tmp_path) -> None:
    out = tmp_path / "demos"
    cmd = ["rollout", str(deadlock_domain(tmp_path)), "--policy", "random", "--episodes", "2"]
    result = CliRunner().invoke(app, [*cmd, "--out", str(out)])
    assert result.exit_code == 1, result.output
    assert ": 0 finished" in " ".join(result.stdout.split())  # the summary is still printed
    assert result.stderr.strip().splitlines() == [
        "no episode finished: 2 of 2 ended stuck (no arc could start, nothing to wait for)"
    ]
    meta = json.loads((out / "metadata.json").read_text())  # the folder is written first
    assert [(e["end"], e["failure"]) for e in meta["episodes"]] == [("stuck", None)] * 2
    assert len(list(out.glob("episode_*.npz"))) == 2


def test_rollout_command_in_kinematic_mode(tmp_path) -> None:
    out = tmp_path / "demos"
    cmd = ["rollout", "DualArmTable-v0", "--mode", "kinematic", "--out", str(out)]
    result = CliRunner().invoke(app, cmd)
    assert result.exit_code == 0, result.output
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["env_kwargs"] == {"mode": "kinematic"}
    assert [e["terminated"] for e in meta["episodes"]] == [True]
    import subprocess
    import sys

    bad = [sys.executable, "-m", "mhandling.cli.app", *cmd[:3], "wishful", "--out", str(out)]
    done = subprocess.run(bad, check=False, capture_output=True, text=True)
    assert done.returncode == 2 and "unknown mode 'wishful'" in done.stderr


def test_rollout_command_refuses_bad_input(tmp_path) -> None:
    import subprocess
    import sys

    cmd = [
        sys.executable,
        "-m",
        "mhandling.cli.app",
        "rollout",
        "NoSuch-v0",
        "--out",
        str(tmp_path),
    ]
    done = subprocess.run(cmd, check=False, capture_output=True, text=True)
    assert done.returncode == 2 and "unknown environment 'NoSuch-v0'" in done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_maskable_ppo_trains_a_few_hundred_steps(env_id: str) -> None:
    import torch
    from sb3_contrib import MaskablePPO

    torch.set_num_threads(1)
    env = gym.make(env_id)
    model = MaskablePPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=2, seed=0)
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, action_masks=env.unwrapped.action_masks(), deterministic=True)
    assert env.unwrapped.action_masks()[int(action)]


def test_bench_env_reports_its_figures() -> None:
    from rich.console import Console

    from mhandling.bench.env import bench_env

    console = Console(record=True, width=100)
    (r,) = bench_env(["mhandling/TwoArmsTwoMobiles-v0"], seconds=0.05, console=console)
    assert r.random_steps_per_s > 0 and r.expert_steps_per_s > 0
    assert r.expert_makespan == 25.0
    assert r.kinematic_arcs_per_s is not None and r.kinematic_arcs_per_s > 0
    assert "TwoArmsTwoMobiles-v0" in console.export_text()


def test_the_readme_snippet_runs_the_expert(capsys) -> None:
    """The first Python block of the README's Gymnasium section, a whole episode of the expert
    in under ten lines, runs as it is and prints the plan's makespan."""
    from pathlib import Path

    text = (Path(__file__).parents[1] / "README.md").read_text()
    section = text.split("## Gymnasium environments", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    assert len([line for line in code.splitlines() if line.strip()]) <= 9
    exec(compile(code, "README.md", "exec"), {})
    assert capsys.readouterr().out.strip() == "25.0"
