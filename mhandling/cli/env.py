"""Environment and baseline commands: ``rollout``, ``train``, ``evaluate``, ``compare``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mhandling.cli.common import check_choice, console, err, exit_if_failed, write
from mhandling.errors import PlanningError
from mhandling.options import ROLLOUT_POLICIES, PolicyName


def rollout(
    env: Annotated[str, typer.Argument(help="Environment id (mhandling/ optional) or scenario.")],
    policy: Annotated[str, typer.Option(help="expert or random.")] = "expert",
    episodes: Annotated[int, typer.Option(help="Number of episodes.")] = 1,
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder of the demonstrations.")] = Path(
        "demos"
    ),
    seed: Annotated[int, typer.Option(help="Seed of the first episode (then +1 each).")] = 0,
    mode: Annotated[str, typer.Option(help="abstract, kinematic or physics.")] = "abstract",
) -> None:
    """Record demonstrations (observations, actions, masks, rewards; format mhandling-demos/1,
    see mhandling.policies.rollout) with a progress bar. Exit 1 when no episode finished (the
    folder is
    written first; why on stderr)."""
    from rich.progress import Progress

    from mhandling.policies.rollout import unfinished, write_rollouts

    check_choice(policy, PolicyName, "--policy", ROLLOUT_POLICIES)
    with Progress(console=err, transient=True) as bar:
        task = bar.add_task(f"{env} ({policy})", total=episodes)
        try:
            meta = write_rollouts(
                env,
                out,
                policy=policy,
                episodes=episodes,
                seed=seed,
                env_kwargs={"mode": mode},
                progress=lambda k: bar.advance(task),
            )
        except OSError as exc:
            raise PlanningError(f"{out}: cannot write ({exc.strerror})") from None
    eps = meta["episodes"]
    done = [e["makespan"] for e in eps if e["terminated"]]
    mean = f", mean makespan {sum(done) / len(done):.2f} s" if done else ""
    console.print(
        f"{len(eps)} episodes of {meta['env_id']} ({policy}) in {out}: {len(done)} finished{mean}",
        highlight=False,
    )
    exit_if_failed(unfinished(meta))


def train(
    algo: Annotated[str, typer.Argument(help="maskable_ppo, ppo, dqn or bc.")],
    env: Annotated[str, typer.Argument(help="Environment id (mhandling/ optional) or scenario.")],
    steps: Annotated[
        int | None, typer.Option(help="Budget (steps; updates for bc) instead of the config's.")
    ] = None,
    seed: Annotated[int, typer.Option(help="Training seed (below 1,000,000).")] = 0,
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder of the runs.")] = Path("runs"),
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue the newest run from its last checkpoint.")
    ] = False,
    config_dir: Annotated[
        Path | None,
        typer.Option("--config-dir", help="Folder of <algo>.yml (default: baselines/)."),
    ] = None,
) -> None:
    """Train an RL baseline with its zoo-style config (baselines/<algo>.yml): progress bar,
    checkpoints, TensorBoard logs when tensorboard is installed (see mhandling.baselines.train)."""
    from rich.progress import MofNCompleteColumn, Progress, TimeRemainingColumn

    from mhandling.baselines.train import TrainingInterrupted
    from mhandling.baselines.train import train as train_run

    columns = (*Progress.get_default_columns()[:2], MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=err, transient=True) as bar:
        task = bar.add_task(f"{algo} on {env}", total=None)

        def show(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        try:
            result = train_run(
                algo, env, steps=steps, seed=seed, out=out, resume=resume,
                config_dir=config_dir, progress=show,
            )  # fmt: skip
        except TrainingInterrupted as exc:
            bar.stop()
            err.print(f"interrupted: {exc}", highlight=False, markup=False, soft_wrap=True)
            raise typer.Exit(130) from None
    console.print(
        f"{algo} on {env}: {result.timesteps} steps in {result.seconds:.0f} s -> {result.model}",
        highlight=False,
        soft_wrap=True,
    )


def evaluate(
    policy: Annotated[
        str, typer.Argument(help="expert, random, greedy, a run or policy folder, or a model .zip.")
    ],
    env: Annotated[str, typer.Argument(help="Environment id (mhandling/ optional) or scenario.")],
    episodes: Annotated[int, typer.Option(help="Number of evaluation episodes.")] = 10,
    seed: Annotated[
        int, typer.Option(help="Offset of the evaluation seeds (1,000,000 + seed).")
    ] = 0,
    mode: Annotated[str, typer.Option(help="abstract, kinematic or physics.")] = "abstract",
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Write the figures as JSON.")
    ] = None,
    table: Annotated[
        Path | None,
        typer.Option(help="Add the result as a row of the comparison in this folder."),
    ] = None,
) -> None:
    """Evaluate a policy: makespan mean and spread, success rate, invalid-action rate,
    decisions per second (see mhandling.baselines.evaluate). With --table, the result
    replaces (or adds) its row in a comparison made by `mhandling compare`. Exit 1 when no
    episode finished (the JSON and the row are written first; why on stderr)."""
    from mhandling.baselines.compare import add_evaluation, check_comparison
    from mhandling.baselines.evaluate import evaluate as evaluate_policy
    from mhandling.baselines.policies import find_saved

    name = policy if policy in tuple(PolicyName) else find_saved(policy).algo
    if table is not None:
        check_comparison(table)  # before the evaluation, which may take minutes
    result = evaluate_policy(policy, env, episodes=episodes, seed=seed, mode=mode)
    if json_out is not None:
        write(json_out, result.write)
    if table is not None:
        add_evaluation(table, name, result)
    ms = (
        f"{result.makespan_mean:.2f} ± {result.makespan_std:.2f} s"
        if result.makespan_mean is not None and result.makespan_std is not None
        else "none finished"
    )
    console.print(
        f"{policy} on {result.env} ({mode}, {episodes} episodes): makespan {ms}, success "
        f"{result.success_rate:.2f}, invalid actions {result.invalid_action_rate:.3f}, "
        f"{result.decisions_per_second:,.0f} decisions/s",
        highlight=False,
    )
    exit_if_failed(result.failure)


def compare(
    envs: Annotated[list[str], typer.Argument(help="Environment ids (mhandling/ optional).")],
    episodes: Annotated[int, typer.Option(help="Evaluation episodes per policy.")] = 20,
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder of the table and plot.")] = Path(
        "comparison"
    ),
    runs: Annotated[Path, typer.Option(help="Folder of the training runs.")] = Path("runs"),
    algo: Annotated[
        list[str] | None, typer.Option("--algo", help="Learned baseline (repeatable; default all).")
    ] = None,
    steps: Annotated[
        int | None, typer.Option(help="Budget of every training (smoke runs).")
    ] = None,
    seed: Annotated[int, typer.Option(help="Training seed.")] = 0,
    save_policies: Annotated[
        Path | None, typer.Option(help="Copy MaskablePPO and BC models to DIR/<algo>_<Env>/.")
    ] = None,
    kinematic: Annotated[
        list[str] | None,
        typer.Option(help="Also evaluate MaskablePPO and the expert in kinematic mode."),
    ] = None,
) -> None:
    """Train every baseline, evaluate them and the expert on the same seeds, write
    comparison.md, comparison.csv and comparison.png (see mhandling.baselines.compare).
    Exit 1 when the expert finished no evaluation episode on an environment, in any evaluated
    mode (a broken factory or simulator; the tables and plot are written first, why on
    stderr); baselines that finish none are rows with no success and do not change the
    status."""
    from rich.progress import MofNCompleteColumn, Progress

    from mhandling.baselines.compare import compare as run_compare
    from mhandling.baselines.compare import expert_failure
    from mhandling.baselines.config import ALGOS

    columns = (*Progress.get_default_columns()[:2], MofNCompleteColumn())
    with Progress(*columns, console=err, transient=True) as bar:
        tasks: dict[str, object] = {}

        def show(name: str, done: int, total: int) -> None:
            if name not in tasks:
                tasks[name] = bar.add_task(name, total=total)
            bar.update(tasks[name], completed=done, total=total)  # type: ignore[arg-type]

        rows = run_compare(
            envs, episodes=episodes, out=out, runs=runs, algos=tuple(algo or ALGOS),
            steps=steps, seed=seed, save_policies=save_policies, kinematic=tuple(kinematic or ()),
            log=lambda line: bar.console.print(line, highlight=False), progress=show,
        )  # fmt: skip
    console.print(f"{len(rows)} rows -> {out / 'comparison.md'}, comparison.csv, comparison.png")
    exit_if_failed(expert_failure(rows))
