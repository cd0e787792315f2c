"""The Gymnasium environments: registration, API checks, rules, seeding, pickling, bad input."""

from __future__ import annotations

import pickle
import subprocess
import sys
import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import mhandling
from mhandling.envs.handling import HandlingEnv, RandomFactoryEnv, no_episode_finished
from mhandling.envs.registration import BUNDLED_ENVS, env_ids
from mhandling.errors import EnvConfigError
from mhandling.planning.domain import Domain
from mhandling.plans.plan import ObjectPlan, Plan, Status, Step
from mhandling.plans.validate import validate_plan
from tests.conftest import random_domain

ENV_IDS = env_ids()


def random_rollout(env: gym.Env, seed: int, steps: int = 200) -> list[tuple]:
    """Seeded random masked actions; what the episode(s) saw, step by step."""
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    out: list[tuple] = [obs.tobytes()]
    base = env.unwrapped
    for _ in range(steps):
        a = int(rng.choice(np.flatnonzero(base.action_masks())))
        obs, r, term, trunc, info = env.step(a)
        out.append((a, obs.tobytes(), r, term, trunc, info["time"]))
        if term or trunc:
            obs, _ = env.reset()
            out.append(obs.tobytes())
    return out


def expert_episode(
    env: gym.Env, seed: int | None = 0
) -> tuple[dict, float, int, mhandling.ExpertPolicy]:
    """Run the expert to the end: the last info, the return, the steps and the policy."""
    expert = mhandling.ExpertPolicy(env)
    obs, _ = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        action, _ = expert.predict(obs)
        assert env.unwrapped.action_masks()[action], "the expert chose a masked action"
        obs, reward, term, trunc, info = env.step(action)
        assert not info["invalid"]
        total += float(reward)
        steps += 1
        if term or trunc:
            return info, total, steps, expert


def domain_envs(
    tmp_path: Path, seeds: Iterable[int], **kwargs: Any
) -> Iterator[tuple[int, Domain, HandlingEnv]]:
    """``(seed, domain, env)`` for the non-empty random domains of ``seeds``."""
    for seed in seeds:
        domain = random_domain(seed, 3)
        if domain.objects:
            path = tmp_path / f"d{seed}.json"
            domain.dump(path)
            yield seed, domain, HandlingEnv(str(path), **kwargs)


def executed_plan(env: HandlingEnv) -> Plan:
    """The arcs the environment ran, as a plan of its domain."""
    tb = env.tables
    steps: dict[int, list[Step]] = {i: [] for i in range(tb.n_obj)}
    for ex in env.core.history:
        i, s, t = tb.en.arcs[ex.action]
        steps[i].append(Step(s, t, ex.start, ex.end))
    objects = tuple(
        ObjectPlan(o.name, Status.PLANNED, tuple(steps[i]))
        for i, o in enumerate(env.domain.objects)
    )
    return Plan(env.domain.scenario, "env", objects)


# ------------------------------------------------------------------------- registration


def test_every_environment_is_registered_on_import() -> None:
    names = [*BUNDLED_ENVS, "RandomFactory"]
    assert sorted(ENV_IDS) == sorted(f"mhandling/{n}-v0" for n in names)
    for env_id in ENV_IDS:
        assert env_id in gym.registry


def test_module_colon_id_makes_the_environment() -> None:
    env = gym.make("mhandling:TwoArmsTwoMobiles-v0")
    assert env.unwrapped.domain.scenario == "two_arms_two_mobiles"


def test_import_and_abstract_environments_load_no_mujoco() -> None:
    code = (
        "import sys, gymnasium, mhandling\n"
        "assert 'mujoco' not in sys.modules, 'import mhandling loaded mujoco'\n"
        "env = gymnasium.make('mhandling/TwoArmsTwoMobiles-v0')\n"
        "env.reset(seed=0); env.step(env.unwrapped.wait_action)\n"
        "assert 'mujoco' not in sys.modules, 'an abstract environment loaded mujoco'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_any_scenario_path_is_an_environment(tmp_path) -> None:
    from mhandling.io.resources import bundled_scenarios

    env = gym.make("mhandling/DualArmTable-v0", scenario=str(bundled_scenarios()["assembly"]))
    assert env.unwrapped.domain.scenario == "assembly"
    domain = random_domain(3, 3)
    domain.dump(tmp_path / "d.json")
    env2 = HandlingEnv(str(tmp_path / "d.json"))
    env2.reset(seed=0)
    assert env2.enumeration.objects == tuple(o.name for o in domain.objects)


# ------------------------------------------------------------------------- API checks


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_and_sb3_checkers_pass_without_warnings(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
        sb3_check_env(env, warn=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_checker_passes_with_rendering(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=48).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeded_runs_are_identical(env_id: str) -> None:
    a = random_rollout(gym.make(env_id), seed=7)
    b = random_rollout(gym.make(env_id), seed=7)
    assert a == b
    assert random_rollout(gym.make(env_id), seed=8) != a


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickled_environment_continues_identically(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    rng = np.random.default_rng(1)
    env.reset(seed=3)
    for _ in range(5):
        env.step(int(rng.choice(np.flatnonzero(env.action_masks()))))
    copy = pickle.loads(pickle.dumps(env))
    for _ in range(40):
        a = int(rng.choice(np.flatnonzero(env.action_masks())))
        assert np.array_equal(env.action_masks(), copy.action_masks())
        r1, r2 = env.step(a), copy.step(a)
        assert np.array_equal(r1[0], r2[0]) and r1[1:4] == r2[1:4]
        if r1[2] or r1[3]:
            assert np.array_equal(env.reset(seed=5)[0], copy.reset(seed=5)[0])
    # and a fresh reset of the copy is the reset of the original
    assert np.array_equal(env.reset(seed=11)[0], copy.reset(seed=11)[0])


def test_random_factory_draws_a_new_factory_per_reset_from_the_seed() -> None:
    env = RandomFactoryEnv(n_arms=2, n_mobiles=2, n_objects=4)
    env.reset(seed=0)
    first = env.domain
    env.reset(seed=1)
    assert env.domain.scenario != first.scenario
    env.reset(seed=0)
    assert env.domain == first
    assert len(env.domain.objects) == 4
    assert sum(e.kind == "mobile" for e in env.domain.end_effectors) == 2


def test_vector_environments() -> None:
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = gym.make_vec("mhandling/TwoArmsTwoMobiles-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2, *venv.single_observation_space.shape)
    wait = venv.single_action_space.n - 1
    obs, rew, *_ = venv.step(np.array([wait, wait]))
    assert rew.shape == (2,)
    venv.close()
    # the worker processes import nothing of ours: "mhandling:" makes gymnasium import it
    sub = SubprocVecEnv([lambda: gym.make("mhandling:RandomFactory-v0") for _ in range(2)])
    sub.seed(0)
    obs = sub.reset()
    masks = np.stack(sub.env_method("action_masks"))
    assert masks.shape == (2, sub.action_space.n) and masks.any(axis=1).all()
    sub.step(np.array([int(np.flatnonzero(m)[0]) for m in masks]))
    sub.close()


# ------------------------------------------------------------------------- decision process


def test_refused_action_costs_the_penalty_and_changes_nothing() -> None:
    env = HandlingEnv("two_arms_two_mobiles", invalid_penalty=2.5)
    obs, _ = env.reset(seed=0)
    mask = env.action_masks()
    refused = int(np.flatnonzero(~mask)[0])
    before = (env.core.t, env.core.state.copy(), env.core.count.copy())
    obs2, reward, term, trunc, info = env.step(refused)
    assert reward == -2.5 and info["invalid"] and not (term or trunc)
    assert np.array_equal(obs, obs2)
    assert env.core.t == before[0] and np.array_equal(env.core.state, before[1])
    assert np.array_equal(env.core.count, before[2]) and not env.core.history


@pytest.mark.parametrize("bad", [-1, 10_000, 1.5, "3", None, np.array([1, 2])])
def test_action_outside_the_space_raises(bad: object) -> None:
    env = HandlingEnv("dual_arm_table")
    env.reset(seed=0)
    with pytest.raises(gym.error.InvalidAction):
        env.step(bad)


def test_wait_jumps_to_the_next_event_and_rewards_minus_elapsed_time() -> None:
    env = HandlingEnv("two_arms_two_mobiles")
    env.reset(seed=0)
    # at t=0 every arm is at its home: nothing can be taken before one has travelled (V3)
    assert not env.action_masks()[:-1].any()
    kl = env.domain.ee("KL")
    first = min(
        env.domain.travel_time("KL", kl.home, o.initial.workspace) for o in env.domain.objects
    )
    _, reward, *_ = env.step(env.wait_action)
    assert env.core.t == pytest.approx(first) and reward == pytest.approx(-first)
    k = int(np.flatnonzero(env.action_masks()[:-1])[0])
    env.step(k)
    ex = env.core.history[0]
    assert ex.end - ex.start == pytest.approx(env.core.bound.duration[k])
    _, reward, *_ = env.step(env.wait_action)
    assert env.core.t == ex.end and reward == pytest.approx(ex.start - ex.end)


def test_random_masked_episodes_keep_the_planner_rules(tmp_path) -> None:
    """Whatever a policy does through the mask, what runs is a valid plan (V1 to V3), on
    arbitrary factories (capacities above one, movable end-effectors of capacity two)."""
    finished = 0
    for seed, domain, env in domain_envs(tmp_path, range(16)):
        rng = np.random.default_rng(seed)
        for episode in range(4):
            env.reset(seed=episode)
            while True:
                a = int(rng.choice(np.flatnonzero(env.action_masks())))
                _, _, term, trunc, info = env.step(a)
                assert not info["invalid"]
                if term or trunc:
                    break
            if term:
                finished += 1
                assert validate_plan(executed_plan(env), domain) == [], (seed, episode)
                assert info["makespan"] == env.core.t
    assert finished >= 20


def test_time_limit_truncates_without_a_makespan() -> None:
    env = HandlingEnv("two_arms_two_mobiles", time_limit=5.0)
    info, *_ = expert_episode(env)
    assert env.core.t == 5.0 and not info["stuck"] and info["end"] == "time_limit"
    assert "makespan" not in info and "timeline" in info and "failure" not in info


def test_step_limit_truncates_and_says_so() -> None:
    env = HandlingEnv("two_arms_two_mobiles", max_steps=3)
    env.reset(seed=0)
    for _ in range(2):
        *_, trunc, info = env.step(env.wait_action)
        assert not trunc and "end" not in info  # only the last step says how it ended
    *_, trunc, info = env.step(env.wait_action)
    assert trunc and not info["stuck"] and info["end"] == "step_limit"
    assert "failure" not in info  # abstract mode: no motion fails


def deadlock_domain(folder: Path) -> Path:
    """A domain JSON in ``folder`` whose two objects need each other's holder: every episode
    ends stuck at its first step."""
    from mhandling.planning.domain import Arc, EndEffector, ObjectSpec, State, Workspace

    a, b = State("A", "g", "w"), State("B", "g", "w")
    domain = Domain(
        "deadlock",
        (EndEffector("A", "arm", True, 1, "w", {}), EndEffector("B", "arm", True, 1, "w", {})),
        (Workspace("w"),),
        (
            ObjectSpec("x", 0.0, a, b, (Arc(a, b, 1.0),)),
            ObjectSpec("y", 0.0, b, a, (Arc(b, a, 1.0),)),
        ),
    )
    domain.dump(folder / "deadlock.json")
    return folder / "deadlock.json"


@pytest.mark.parametrize("wrapped", [False, True])
def test_a_step_after_the_end_raises_reset_needed(wrapped: bool) -> None:
    """Terminated or truncated, an episode takes no more steps (the clock stays at its end)
    until a reset; nor does one before the first reset. With gym.make's wrappers too."""
    made = gym.make("mhandling/DualArmTable-v0", max_steps=500)
    env = made if wrapped else made.unwrapped
    base = env.unwrapped
    if not wrapped:  # gym.make's OrderEnforcing says so before the first reset
        with pytest.raises(gym.error.ResetNeeded, match="no episode has started"):
            env.step(base.wait_action)
    info, *_ = expert_episode(env)
    assert info["end"] == "delivered"
    end = base.core.t
    with pytest.raises(gym.error.ResetNeeded, match=r"ended with every object delivered at t = "):
        env.step(base.wait_action)
    assert base.core.t == end == info["makespan"]
    env.reset(seed=1)
    env.step(base.wait_action)  # a new episode steps again
    short = gym.make("mhandling/DualArmTable-v0", max_steps=1)
    short = short if wrapped else short.unwrapped
    short.reset(seed=0)
    *_, trunc, info = short.step(short.unwrapped.wait_action)
    assert trunc and info["end"] == "step_limit"
    with pytest.raises(gym.error.ResetNeeded, match="ended at the step limit"):
        short.step(short.unwrapped.wait_action)


def test_stuck_episode_is_truncated(tmp_path) -> None:
    """Two objects that need each other's holder: nothing can happen, the episode ends."""
    env = HandlingEnv(str(deadlock_domain(tmp_path)))
    env.reset(seed=0)
    mask = env.action_masks()
    assert mask.tolist() == [False, False, True]  # never all false
    _, _, term, trunc, info = env.step(env.wait_action)
    assert info["invalid"] and trunc and not term and info["stuck"]
    assert info["end"] == "stuck" and "failure" not in info


def test_no_episode_finished_counts_the_ends_and_names_the_motion_failure() -> None:
    assert no_episode_finished(["stuck", "delivered"], [None, None]) is None
    assert no_episode_finished(["stuck"] * 2, [None, None]) == (
        "no episode finished: 2 of 2 ended stuck (no arc could start, nothing to wait for)"
    )
    broken = "o1: A -> B: move KL o1 @w at 1.00 s: injected failure (ee=KL,after=0,times=0)"
    assert no_episode_finished(["step_limit"] * 2, [broken] * 2) == (
        f"no episode finished: 2 of 2 ended at the step limit; motion failed: {broken}"
    )
    other = "o2: A -> B: move KL o2 @w at 3.00 s: KL: no path within 1 s"
    ends = ["time_limit", "step_limit", "step_limit", "time_limit", "time_limit"]
    assert no_episode_finished(ends, [None, broken, other, other, None]) == (
        "no episode finished: 3 of 5 ended at the time limit, 2 at the step limit; "
        f"motion failed in 3 (2 different failures), e.g. {other}"
    )


def test_info_carries_the_timeline_of_holds() -> None:
    env = HandlingEnv("dual_arm_table")
    info, *_ = expert_episode(env)
    timeline = info["timeline"]
    assert info["end"] == "delivered" and not info["stuck"] and "failure" not in info
    assert set(timeline) == {e.name for e in env.domain.end_effectors}
    for obj in env.domain.objects:  # every object ends held forever by its goal holder
        ends = [e for o, _, e in timeline[obj.goal.ee] if o == obj.name]
        assert ends and ends[-1] == float("inf")
    for ee in env.domain.end_effectors:  # no more holds at once than the capacity
        for _, start, _ in timeline[ee.name]:
            held = sum(1 for _, s, e in timeline[ee.name] if s <= start < e)
            assert held <= ee.capacity


# ------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("env_id", "kwargs", "message"),
    [
        ("mhandling/NoSuchFactory-v0", {}, "NoSuchFactory"),
        ("mhandling/TwoArmsTwoMobiles-v0", {"scenario": "/no/such/file.yaml"}, "/no/such/file"),
        ("mhandling/TwoArmsTwoMobiles-v0", {"mode": "fast"}, "abstract, kinematic, physics"),
        ("mhandling/TwoArmsTwoMobiles-v0", {"time_limit": -1.0}, "time_limit"),
        ("mhandling/TwoArmsTwoMobiles-v0", {"time_limit": 0}, "time_limit"),
        ("mhandling/TwoArmsTwoMobiles-v0", {"max_steps": 0}, "max_steps"),
        ("mhandling/TwoArmsTwoMobiles-v0", {"invalid_penalty": -1}, "invalid_penalty"),
        ("mhandling/TwoArmsTwoMobiles-v0", {"render_mode": "movie"}, "render_mode"),
        ("mhandling/TwoArmsTwoMobiles-v0", {"planner": "astar"}, "sipp"),
        ("mhandling/RandomFactory-v0", {"n_objects": 0}, "n_objects"),
        ("mhandling/RandomFactory-v0", {"n_arms": 0}, "n_arms"),
        ("mhandling/RandomFactory-v0", {"n_mobiles": -1}, "n_mobiles"),
        ("mhandling/RandomFactory-v0", {"n_arms": 2.5}, "n_arms"),
        ("mhandling/RandomFactory-v0", {"speed": 2}, "unknown argument"),
        ("mhandling/Assembly-v0", {"colour": "red"}, "unknown argument"),
        (
            "mhandling/DualArmTable-v0",
            {"mode": "kinematic", "failures": ["ee=GHOST,times=0"]},
            "unknown end-effector 'GHOST'",
        ),
    ],
)
def test_bad_arguments_fail_at_make(env_id: str, kwargs: dict, message: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium's own warning about an unknown render_mode
        with pytest.raises(gym.error.Error, match=message.replace(".", r"\.")):
            gym.make(env_id, **kwargs)


def test_scenario_without_objects_is_refused(tmp_path) -> None:
    domain = random_domain(1, 3).with_objects(())
    domain.dump(tmp_path / "empty.json")
    with pytest.raises(EnvConfigError, match="no objects"):
        HandlingEnv(str(tmp_path / "empty.json"))


def test_human_rendering_needs_a_display(monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(EnvConfigError, match="display"):
        gym.make("mhandling/TwoArmsTwoMobiles-v0", render_mode="human")


# ------------------------------------------------------------------------- rendering


def test_rgb_array_frames_of_the_scene_follow_the_objects() -> None:
    env = gym.make("mhandling/DualArmTable-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (120, 160, 3) and first.dtype == np.uint8 and first.std() > 5
    expert = mhandling.ExpertPolicy(env)
    for _ in range(12):
        env.step(expert.action())
    assert not np.array_equal(env.render(), first)


def test_record_video_wrapper_writes_a_video(tmp_path) -> None:
    env = gym.make("mhandling/RandomFactory-v0", render_mode="rgb_array", width=96, height=64)
    folder = tmp_path / "videos"
    env = gym.wrappers.RecordVideo(env, str(folder), episode_trigger=lambda k: True)
    env.reset(seed=0)
    expert = mhandling.ExpertPolicy(env)
    while True:
        _, _, term, trunc, _ = env.step(expert.action())
        if term or trunc:
            break
    env.close()
    videos = list(folder.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


def test_environment_errors_live_in_mhandling_errors_with_their_bases() -> None:
    import importlib

    from mhandling import errors

    assert issubclass(errors.EnvConfigError, errors.MhandlingError)
    assert issubclass(errors.EnvConfigError, gym.error.Error)
    assert issubclass(errors.EnvConfigError, ValueError)
    assert issubclass(errors.ModeUnavailableError, errors.EnvConfigError)
    assert issubclass(errors.BaselineConfigError, errors.InputError)
    assert issubclass(errors.RunError, errors.MhandlingError)
    for old in ("mhandling.env_errors", "mhandling.baselines.errors"):
        sys.modules.pop(old, None)
        with pytest.warns(DeprecationWarning, match="import mhandling.errors instead"):
            module = importlib.import_module(old)
        assert module.EnvConfigError is errors.EnvConfigError
        assert module.RunError is errors.RunError


def test_every_id_is_registered_at_the_new_module_paths() -> None:
    for env_id in ENV_IDS:
        entry = gym.spec(env_id).entry_point
        assert entry in (
            "mhandling.envs.handling:HandlingEnv",
            "mhandling.envs.handling:RandomFactoryEnv",
        )
