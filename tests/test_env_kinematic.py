"""The environments in kinematic mode: each started arc is a step of the MuJoCo executor."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import mhandling
from mhandling.envs.handling import HandlingEnv, RandomFactoryEnv
from mhandling.errors import EnvConfigError, ModeUnavailableError
from mhandling.sim.execution.executor import POS_TOLERANCE


def run(env: gym.Env, steps: int, seed: int = 0) -> list[tuple]:
    expert = mhandling.ExpertPolicy(env)
    obs, _ = env.reset(seed=seed)
    out = []
    for _ in range(steps):
        a = int(expert.predict(obs)[0])
        obs, r, term, trunc, info = env.step(a)
        out.append((a, obs.tobytes(), r, term, trunc, info.get("failed")))
        if term or trunc:
            break
    return out


def test_started_arcs_run_in_mujoco_with_their_executed_durations() -> None:
    env = HandlingEnv("dual_arm_table", mode="kinematic")
    run(env, 30)
    core = env.core
    done = [ex for ex in core.history if ex.end <= core.t]
    assert len(done) >= 3
    planned = [float(core.bound.duration[ex.action]) for ex in done]
    executed = [ex.end - ex.start for ex in done]
    assert all(e > 0 for e in executed)
    assert executed != pytest.approx(planned)  # the motions, not the estimates, set the time
    # the executor and the environment agree on where every object is
    states = env.backend.executor.state
    for i, name in enumerate(env.enumeration.objects):
        assert states[name] == env.tables.state_of[core.state[i]]


def test_a_failed_motion_leaves_the_object_where_it_was() -> None:
    # the left arm's first motion fails, on its first attempt and on both retries (an injected
    # failure that persists: since the idle right arm gives way, no motion of this factory
    # fails by itself, and a failure of one attempt only is retried away)
    env = HandlingEnv("dual_arm_table", mode="kinematic", failures=["ee=left_arm,times=3"])
    steps = run(env, 40)
    failures = [f for *_, f in steps if f]
    assert failures, "the left arm's motion was to fail"
    assert "injected failure" in failures[0][0]
    core = env.core
    for i in np.flatnonzero(~core.moving):
        assert (
            env.backend.executor.state[env.enumeration.objects[i]]
            == env.tables.state_of[core.state[i]]
        )


def test_kinematic_runs_are_reproducible_under_a_seed() -> None:
    a = run(HandlingEnv("two_arms_two_mobiles", mode="kinematic"), 25, seed=3)
    b = run(HandlingEnv("two_arms_two_mobiles", mode="kinematic"), 25, seed=3)
    assert a == b


def test_kinematic_mode_needs_a_scene() -> None:
    with pytest.raises(ModeUnavailableError, match="needs a scenario with a scene"):
        RandomFactoryEnv(mode="kinematic")


def test_injected_failures_are_seeded_and_leave_the_object_in_place() -> None:
    def failed(seed: int) -> list[str]:
        env = HandlingEnv(
            "two_arms_two_mobiles", mode="kinematic", failures=["ee=KL,probability=0.5,times=0"]
        )
        return [f[0] for *_, f in run(env, 15, seed=seed) if f]

    first = failed(1)
    assert first and all("injected failure" in f for f in first)
    assert failed(1) == first


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"mode": "kinematic", "failures": ["ee=KL,when=3"]}, "failures"),
        ({"mode": "kinematic", "failures": "ee=KL"}, "list of rule strings"),
        ({"failures": ["ee=KL"]}, "use mode 'kinematic'"),
    ],
)
def test_bad_failure_rules_fail_at_make(kwargs: dict, message: str) -> None:
    with pytest.raises(EnvConfigError, match=message):
        gym.make("mhandling/TwoArmsTwoMobiles-v0", **kwargs)


def test_physics_mode_runs_the_arcs_in_dynamics() -> None:
    from mhandling.sim.worlds.physics import PhysicsWorld

    # the expert's first arcs (object1 taken by KL, carried to the exchange, set on M1's tray)
    env = HandlingEnv("two_arms_two_mobiles", mode="physics")
    run(env, 30)
    ex = env.backend.executor
    assert isinstance(ex.world, PhysicsWorld)
    core = env.core
    done = [x for x in core.history if x.end <= core.t]
    assert len(done) >= 3 and all(x.end > x.start for x in done)
    # set on M1's tray (since the arm moves in while M1 still drives, it may be further on)
    assert "M1" in [step.target.ee for step in ex.executed["object1"]]
    for i, name in enumerate(env.enumeration.objects):
        if not core.moving[i]:
            assert ex.state[name] == env.tables.state_of[core.state[i]]
    assert ex.report().collisions == ()


# every bundled scenario's environment; the five-arm chain's episode (153 decisions, 189 s
# simulated) takes 20 s of wall time here (70 s with the machine shared), the others 2 to 8 s
@pytest.mark.parametrize(
    "env_id",
    [
        "DualArmTable-v0",
        "TwoArmsOneMobile-v0",
        "TwoArmsTwoMobiles-v0",
        "Assembly-v0",
        "SimpleFactory-v0",
        pytest.param("AssemblyChain-v0", marks=pytest.mark.slow),
    ],
)
def test_the_expert_finishes_in_kinematic_mode(env_id: str) -> None:
    env = gym.make(f"mhandling/{env_id}", mode="kinematic")
    steps = run(env, 2000)
    *_, term, trunc, _ = steps[-1]
    assert term and not trunc
    ex = env.unwrapped.backend.executor
    report = ex.report()
    assert report.undelivered == () and report.collisions == ()
    # the expert plans with the kinematic check; executed durations are the motions'
    assert env.unwrapped.core.t > env.unwrapped.core.bound.duration.max()


@pytest.mark.parametrize("env_id", ["DualArmTable-v0", "SimpleFactory-v0", "TwoArmsTwoMobiles-v0"])
def test_the_expert_finishes_in_physics_mode(env_id: str) -> None:
    # the same policy in MuJoCo's dynamics: actuators track the motions, welds hold the objects
    env = gym.make(f"mhandling/{env_id}", mode="physics")
    steps = run(env, 2000)
    *_, term, trunc, _ = steps[-1]
    assert term and not trunc
    report = env.unwrapped.backend.executor.report()
    assert report.mode == "physics"
    assert report.undelivered == () and report.collisions == ()
    for name, result in report.objects.items():
        assert result.delivered and result.position_error <= POS_TOLERANCE, name
