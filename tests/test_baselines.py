"""RL baselines: configs, train and evaluate smoke runs for every algorithm, resumption,
the greedy rule, behaviour cloning, compare, and bad input (exit status 2)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import yaml

from mhandling.baselines.config import ALGOS, EVAL_SEED, load_config
from mhandling.baselines.evaluate import evaluate
from mhandling.baselines.train import latest_checkpoint, train
from mhandling.errors import BaselineConfigError, RunError, TrainingInterrupted
from tests.test_bad_input import run
from tests.test_env import deadlock_domain

ENV = "TwoArmsOneMobile-v0"
RESULT_ENVS = (
    "TwoArmsOneMobile-v0",
    "TwoArmsTwoMobiles-v0",
    "SimpleFactory-v0",
    "RandomFactory-v0",
)


def small_config(tmp_path: Path, algo: str, **extra: object) -> Path:
    """A config folder with a small ``<algo>.yml`` (short rollouts, one environment)."""
    entry: dict[str, object] = {"n_timesteps": 256, "n_envs": 1, "checkpoint_freq": 128}
    if algo in ("maskable_ppo", "ppo"):
        entry.update(n_steps=64, batch_size=64, n_epochs=1)
    entry.update(extra)
    (tmp_path / f"{algo}.yml").write_text(yaml.safe_dump({"default": entry}))
    return tmp_path


@pytest.mark.parametrize("algo", ALGOS)
def test_bundled_configs_load_for_the_result_envs(algo: str) -> None:
    for env in RESULT_ENVS:
        cfg = load_config(algo, f"mhandling/{env}")
        assert cfg.algo == algo and cfg.env == env and cfg.n_timesteps >= 1
        assert cfg.policy_kwargs["net_arch"]


@pytest.mark.parametrize(
    ("entry", "fragment"),
    [
        ({"n_timesteps": 10, "learning_rat": 0.1}, "default: learning_rat: unknown key"),
        ({"n_timesteps": -5}, "default: n_timesteps: must be at least 1"),
        ({"n_timesteps": "many"}, "default: n_timesteps: must be an integer"),
        ({"n_timesteps": 10, "learning_rate": "fast"}, "default: learning_rate: must be a number"),
        ({"n_timesteps": 10, "n_steps": -64}, "default: n_steps: must be at least 0"),
        ({"n_timesteps": 10, "policy_kwargs": {"net_arch": [64, "x"]}}, "net_arch: must be a list"),
        ({"n_timesteps": 10, "policy": "CnnPolicy"}, "only MlpPolicy"),
        ({"n_steps": 64}, "n_timesteps is missing"),
    ],
)
def test_bad_config_is_one_line_and_exit_2(
    tmp_path: Path,
    entry: dict[str, object],
    fragment: str,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    (tmp_path / "ppo.yml").write_text(yaml.safe_dump({"default": entry}))
    with pytest.raises(BaselineConfigError, match=fragment):
        load_config("ppo", ENV, tmp_path)
    args = ["train", "ppo", ENV, "--config-dir", str(tmp_path), "--out", str(tmp_path / "r")]
    code, _, err = run(args, capsys, monkeypatch)
    assert code == 2 and fragment in err and str(tmp_path / "ppo.yml") in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_bad_bc_finetune_key_and_missing_entry(tmp_path: Path) -> None:
    (tmp_path / "bc.yml").write_text(
        yaml.safe_dump({"default": {"n_timesteps": 5, "finetune": {"n_stepz": 3}}})
    )
    with pytest.raises(BaselineConfigError, match="finetune: n_stepz: unknown key"):
        load_config("bc", ENV, tmp_path)
    (tmp_path / "dqn.yml").write_text(yaml.safe_dump({"SimpleFactory-v0": {"n_timesteps": 5}}))
    with pytest.raises(BaselineConfigError, match="no entry and no 'default'"):
        load_config("dqn", ENV, tmp_path)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["train", "a2c", ENV], "unknown algorithm 'a2c'"),
        (["train", "ppo", "Nowhere-v0"], "unknown environment 'Nowhere-v0'"),
        (["train", "ppo", ENV, "--seed", str(EVAL_SEED)], "evaluation seeds start at"),
        (["train", "ppo", ENV, "--resume"], "no run of ppo on TwoArmsOneMobile-v0 to resume"),
        (["evaluate", "no/such/run", ENV], "no/such/run: no such run folder or policy"),
        (["evaluate", "expert", ENV, "--episodes", "0"], "episodes must be at least 1"),
        (["compare", ENV, "--algo", "sac"], "unknown algorithm 'sac'"),
        (["evaluate", "expert", ENV, "--mode", "dream"], "unknown mode 'dream'"),
    ],
)
def test_bad_arguments_exit_2(
    args: list[str],
    fragment: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = run(args, capsys, monkeypatch)
    assert code == 2 and fragment in err and "Traceback" not in err


def test_evaluate_exits_1_with_the_reason_when_no_episode_finished(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    report = tmp_path / "eval.json"
    args = ["evaluate", "random", str(deadlock_domain(tmp_path)), "--episodes", "3"]
    code, stdout, err = run([*args, "--json", str(report)], capsys, monkeypatch)
    assert code == 1, (stdout, err)
    assert "makespan none finished, success 0.00" in stdout  # the figures are still printed
    lines = [line for line in err.splitlines() if line.strip()]
    assert lines == [
        "no episode finished: 3 of 3 ended stuck (no arc could start, nothing to wait for)"
    ]
    data = json.loads(report.read_text())  # and written
    assert data["ends"] == ["stuck"] * 3 and data["failures"] == [None] * 3


def test_evaluate_a_folder_that_is_not_a_run(tmp_path: Path) -> None:
    with pytest.raises(RunError, match=r"neither model\.zip nor a checkpoint"):
        evaluate(tmp_path, ENV, episodes=1)


@pytest.mark.parametrize("algo", ALGOS)
def test_train_and_evaluate_smoke(
    algo: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    out = tmp_path / "runs"
    code, stdout, err = run(
        ["train", algo, ENV, "--steps", "300", "--seed", "3", "--out", str(out)],
        capsys,
        monkeypatch,
    )
    assert code == 0, err
    folder = out / algo / f"{ENV}_1"
    assert (folder / "model.zip").is_file()
    cfg = yaml.safe_load((folder / "config.yml").read_text())
    assert cfg["algo"] == algo and cfg["seed"] == 3 and cfg["n_timesteps"] == 300
    curve = folder / ("bc_curve.csv" if algo == "bc" else "curve.csv")
    assert curve.is_file()
    if algo == "bc":
        rows = list(csv.DictReader(curve.open()))
        assert len(rows) == 300 and float(rows[-1]["loss"]) < float(rows[0]["loss"])
    report = tmp_path / "eval.json"
    code, stdout, err = run(
        ["evaluate", str(folder), ENV, "--episodes", "2", "--json", str(report)],
        capsys,
        monkeypatch,
    )
    assert f"on mhandling/{ENV} (abstract, 2 episodes)" in stdout and "decisions/s" in stdout
    data = json.loads(report.read_text())  # written whether or not an episode finished
    if data["success_rate"] > 0:
        assert code == 0, err
    else:  # a few hundred steps may not be enough
        assert code == 1 and err.strip().startswith("no episode finished: 2 of 2 ended "), err
    for key in ("makespan_mean", "makespan_std", "success_rate", "invalid_action_rate"):
        assert key in data
    assert data["episodes"] == 2 and data["seed"] == EVAL_SEED and data["decisions_per_second"] > 0
    if algo in ("maskable_ppo", "bc"):
        assert data["invalid_action_rate"] == 0.0  # these see the mask
    assert (out / algo / f"{ENV}_1").is_dir()


@pytest.mark.parametrize(
    ("policy", "makespan"), [("expert", 37.0), ("greedy", None), ("random", None)]
)
def test_named_policies(policy: str, makespan: float | None) -> None:
    ev = evaluate(policy, ENV, episodes=3)
    assert ev.success_rate == 1.0 and ev.invalid_action_rate == 0.0 and ev.episodes == 3
    assert ev.makespan_mean is not None
    if makespan is not None:
        assert ev.makespan_mean == pytest.approx(makespan) and ev.makespan_std == 0.0


def test_greedy_rule_finishes_every_small_factory_far_below_random() -> None:
    for env in RESULT_ENVS:
        greedy = evaluate("greedy", env, episodes=5)
        rand = evaluate("random", env, episodes=5)
        expert = evaluate("expert", env, episodes=5)
        assert greedy.success_rate == 1.0 and greedy.invalid_action_rate == 0.0
        assert greedy.makespan_mean is not None and rand.makespan_mean is not None
        assert expert.makespan_mean is not None
        assert greedy.makespan_mean < 0.6 * rand.makespan_mean
        assert greedy.makespan_mean < 1.3 * expert.makespan_mean


def test_random_factory_evaluation_seeds_draw_different_factories() -> None:
    ev = evaluate("expert", "RandomFactory-v0", episodes=6)
    assert len({m for m in ev.makespans}) > 1 and ev.makespan_std is not None
    again = evaluate("expert", "RandomFactory-v0", episodes=6)
    assert again.makespans == ev.makespans


def test_behaviour_cloning_reproduces_the_expert(tmp_path: Path) -> None:
    result = train("bc", ENV, steps=400, seed=0, out=tmp_path)
    demos = result.run / "demos" / "metadata.json"
    assert json.loads(demos.read_text())["policy"] == "expert"
    ev = evaluate(result.run, ENV, episodes=2)
    assert ev.success_rate == 1.0 and ev.makespan_mean == pytest.approx(37.0)


def test_behaviour_cloning_then_maskable_ppo_fine_tuning(tmp_path: Path) -> None:
    cfg = small_config(
        tmp_path, "bc", n_timesteps=50, finetune_timesteps=128, finetune={"n_steps": 64}
    )
    result = train("bc", ENV, out=tmp_path / "runs", config_dir=cfg)
    from sb3_contrib import MaskablePPO

    model = MaskablePPO.load(str(result.model))
    assert model.num_timesteps >= 128 and model.n_steps == 64
    assert len(list(csv.DictReader((result.run / "bc_curve.csv").open()))) == 50
    assert (result.run / "curve.csv").is_file()  # the fine-tuning's training episodes


def test_interrupted_training_keeps_a_checkpoint_and_resumes(tmp_path: Path) -> None:
    from stable_baselines3.common.callbacks import BaseCallback

    class Interrupt(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps >= 700:
                raise KeyboardInterrupt
            return True

    (tmp_path / "cfg").mkdir()
    cfg = small_config(tmp_path / "cfg", "maskable_ppo", n_timesteps=1400, checkpoint_freq=256)
    with pytest.raises(TrainingInterrupted, match="--resume"):
        train("maskable_ppo", ENV, out=tmp_path / "runs", config_dir=cfg, callbacks=[Interrupt()])
    run_dir = tmp_path / "runs" / "maskable_ppo" / f"{ENV}_1"
    ckpt = latest_checkpoint(run_dir)
    assert ckpt is not None and ckpt[1] == 700 and not (run_dir / "model.zip").exists()
    before = list(csv.DictReader((run_dir / "curve.csv").open()))
    assert before and all(int(r["timesteps"]) <= 700 for r in before)
    result = train("maskable_ppo", ENV, out=tmp_path / "runs", resume=True)
    assert result.run == run_dir and 1400 <= result.timesteps < 1400 + 64 and result.model.is_file()
    from sb3_contrib import MaskablePPO

    assert MaskablePPO.load(str(result.model)).num_timesteps == result.timesteps
    after = list(csv.DictReader((run_dir / "curve.csv").open()))
    assert after[: len(before)] == before and int(after[-1]["timesteps"]) > 700


def test_compare_writes_table_and_plot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "cmp"
    args = ["compare", ENV, "--episodes", "2", "--steps", "200", "--algo", "bc", "--algo", "dqn"]
    args += [
        "--out",
        str(out),
        "--runs",
        str(tmp_path / "runs"),
        "--save-policies",
        str(tmp_path / "pol"),
    ]
    code, _, err = run(args, capsys, monkeypatch)
    assert code == 0, err
    rows = {r["policy"]: r for r in csv.DictReader((out / "comparison.csv").open())}
    assert list(rows) == ["expert", "greedy", "random", "bc", "dqn"]
    assert (
        rows["expert"]["ratio_to_expert"] == "1.000" and rows["expert"]["makespan_mean"] == "37.00"
    )
    assert float(rows["random"]["ratio_to_expert"]) > 1.5
    assert rows["bc"]["train_steps"] == "200"
    md = (out / "comparison.md").read_text()
    assert "| TwoArmsOneMobile-v0 | expert | abstract | 37.00 ± 0.00 | 1.000 |" in md
    assert (out / "comparison.png").stat().st_size > 10_000
    assert json.loads((out / "evaluations" / ENV / "dqn.json").read_text())["episodes"] == 2
    assert (tmp_path / "pol" / f"bc_{ENV}" / "model.zip").is_file()
    assert not (tmp_path / "pol" / f"dqn_{ENV}").exists()


def test_compare_exits_1_when_the_expert_finishes_no_episode(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # the domain's relative name is its folder in the comparison
    deadlock_domain(tmp_path)
    args = ["compare", "deadlock.json", "--episodes", "1", "--steps", "64", "--algo", "dqn"]
    code, stdout, err = run([*args, "--out", "cmp", "--runs", "runs"], capsys, monkeypatch)
    assert code == 1, (stdout, err)
    rows = list(csv.DictReader((tmp_path / "cmp" / "comparison.csv").open()))
    assert [r["policy"] for r in rows] == ["expert", "greedy", "random", "dqn"]  # written first
    assert (tmp_path / "cmp" / "comparison.png").is_file()
    assert err.strip().splitlines()[-1] == (
        "expert on deadlock.json (abstract): no episode finished: 1 of 1 ended stuck "
        "(no arc could start, nothing to wait for)"
    )
