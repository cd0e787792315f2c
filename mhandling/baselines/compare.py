"""``mhandling compare``: every baseline and the expert on the same evaluation seeds.

:func:`compare` evaluates the expert, ``greedy`` and ``random`` by name and trains and
evaluates every learned baseline (optionally the MaskablePPO policy and the expert in
``kinematic`` mode too), then writes ``comparison.md``, ``comparison.csv``,
``comparison.png`` and ``evaluations/<Env>/<policy>.json``. An expert that finishes no episode
means a broken factory or simulator (:func:`expert_failure`). See docs/baselines.md.
"""

from __future__ import annotations

import csv
import functools
import math
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from mhandling.baselines.config import ALGOS, check_algo, env_key
from mhandling.baselines.evaluate import Evaluation, evaluate
from mhandling.errors import RunError

#: MaskablePPO's target: makespan at most this many times the expert's (bundled factories).
TARGET_RATIO = 1.10
#: Policies whose saved models go to ``save_policies``.
SAVED_ALGOS = ("maskable_ppo", "bc")
#: Environments that draw a new factory every episode (no target, generalization).
GENERALIZATION_ENVS = ("RandomFactory-v0",)
COLUMNS = (
    "env", "policy", "mode", "makespan_mean", "makespan_std", "ratio_to_expert", "success_rate",
    "invalid_action_rate", "decisions_per_second", "train_steps", "train_seconds", "target",
)  # fmt: skip


@dataclass(frozen=True)
class Row:
    """One line of the comparison table."""

    env: str
    policy: str
    mode: str
    evaluation: Evaluation
    ratio: float | None
    train_steps: int | None
    train_seconds: float | None
    target: str
    curve: Path | None = None

    def cells(self) -> dict[str, str]:
        e = self.evaluation

        def num(v: float | None, fmt: str) -> str:
            return "" if v is None or not math.isfinite(v) else format(v, fmt)

        return {
            "env": self.env,
            "policy": self.policy,
            "mode": self.mode,
            "makespan_mean": num(e.makespan_mean, ".2f"),
            "makespan_std": num(e.makespan_std, ".2f"),
            "ratio_to_expert": num(self.ratio, ".3f"),
            "success_rate": num(e.success_rate, ".2f"),
            "invalid_action_rate": num(e.invalid_action_rate, ".3f"),
            "decisions_per_second": num(e.decisions_per_second, ".0f"),
            "train_steps": "" if self.train_steps is None else str(self.train_steps),
            "train_seconds": num(self.train_seconds, ".0f"),
            "target": self.target,
        }


def _target(env: str, policy: str, ratio: float | None) -> str:
    if policy != "maskable_ppo":
        return ""
    if env in GENERALIZATION_ENVS:
        return "generalization (no target)"
    if ratio is None:
        return f"missed (no success; target <= {TARGET_RATIO:.2f})"
    return f"{'met' if ratio <= TARGET_RATIO + 1e-9 else 'missed'} (<= {TARGET_RATIO:.2f})"


class _EnvRows:
    """Evaluates the policies of one environment into rows, ratios to its expert."""

    def __init__(
        self, env: str, folder: Path, episodes: int, rows: list[Row], log: Callable[[str], None]
    ) -> None:
        self.env, self.folder, self.episodes, self.rows, self.log = env, folder, episodes, rows, log
        self.expert: dict[str, float | None] = {}
        folder.mkdir(parents=True, exist_ok=True)

    def add(
        self,
        policy: str,
        spec: str | Path,
        mode: str = "abstract",
        train_steps: int | None = None,
        train_seconds: float | None = None,
        curve: Path | None = None,
    ) -> Row:
        ev = evaluate(spec, self.env, episodes=self.episodes, mode=mode)
        ev.write(self.folder / f"{policy}{'' if mode == 'abstract' else '-' + mode}.json")
        if policy == "expert":
            self.expert[mode] = ev.makespan_mean
        ref = self.expert.get(mode)
        ratio = ev.makespan_mean / ref if ev.makespan_mean is not None and ref else None
        target = _target(self.env, policy, ratio) if mode == "abstract" else ""
        row = Row(self.env, policy, mode, ev, ratio, train_steps, train_seconds, target, curve)
        self.rows.append(row)
        made = row.cells()["makespan_mean"] or "-"
        why = f" ({ev.failure})" if ev.failure else ""
        self.log(
            f"{self.env} {policy} ({mode}): makespan {made}, success {ev.success_rate:.2f}{why}"
        )
        return row


def expert_failure(rows: Sequence[Row]) -> str | None:
    """Why a comparison failed, one line: the expert finished no episode on an environment (in
    some mode), e.g. ``expert on TwoArmsTwoMobiles-v0 (kinematic): no episode finished: ...``,
    several joined by ``; ``; None when the expert finished an episode everywhere (the other
    policies may finish none)."""
    failed = [
        f"expert on {r.env} ({r.mode}): {r.evaluation.failure}"
        for r in rows
        if r.policy == "expert" and r.evaluation.failure
    ]
    return "; ".join(failed) or None


def save_policy(run: Path, dest: Path) -> None:
    """Copy a run's config and curves to ``dest`` (a committed policy folder) and its model
    without the optimizer's moment estimates (a third of the size; the weights, and so every
    prediction, are the same; a fine-tuning from it starts Adam afresh)."""
    from mhandling.baselines.policies import find_saved, load_model

    dest.mkdir(parents=True, exist_ok=True)
    for name in ("config.yml", "curve.csv", "bc_curve.csv"):
        if (run / name).is_file():
            shutil.copy2(run / name, dest / name)
    model = load_model(find_saved(run))
    model.policy.optimizer.state.clear()
    model.save(str(dest / "model.zip"))


def compare(
    envs: Sequence[str],
    *,
    episodes: int = 20,
    out: str | Path = "comparison",
    runs: str | Path = "runs",
    algos: Sequence[str] = ALGOS,
    steps: int | None = None,
    seed: int = 0,
    save_policies: str | Path | None = None,
    kinematic: Sequence[str] = (),
    config_dir: str | Path | None = None,
    log: Callable[[str], None] = print,
    progress: Callable[[str, int, int], None] | None = None,
) -> list[Row]:
    """Run the comparison (outputs: docs/baselines.md#commands); return its rows."""
    from mhandling.baselines.train import train
    from mhandling.errors import ModeUnavailableError

    for algo in algos:
        check_algo(algo)
    out = Path(out)
    (out / "evaluations").mkdir(parents=True, exist_ok=True)
    rows: list[Row] = []
    for env_id in envs:
        env = env_key(env_id)
        table = _EnvRows(env, out / "evaluations" / env, episodes, rows, log)
        table.add("expert", "expert")
        table.add("greedy", "greedy")
        table.add("random", "random")
        trained: dict[str, Path] = {}
        for algo in algos:
            report = None
            if progress is not None:
                report = functools.partial(progress, f"{env} {algo}")
            result = train(
                algo, env, steps=steps, seed=seed, out=runs, config_dir=config_dir, progress=report
            )
            trained[algo] = result.run
            curve = result.run / "curve.csv"
            table.add(
                algo,
                result.run,
                train_steps=result.timesteps,
                train_seconds=result.seconds,
                curve=curve if curve.is_file() else None,
            )
            if save_policies is not None and algo in SAVED_ALGOS:
                save_policy(result.run, Path(save_policies) / f"{algo}_{env}")
        if env in [env_key(k) for k in kinematic] and "maskable_ppo" in trained:
            try:
                table.add("expert", "expert", mode="kinematic")
                table.add("maskable_ppo", trained["maskable_ppo"], mode="kinematic")
            except ModeUnavailableError as exc:
                log(f"{env}: no kinematic evaluation: {exc}")
    write_tables(rows, out)
    plot(rows, out / "comparison.png")
    return rows


def write_tables(rows: Sequence[Row], out: Path) -> None:
    """``comparison.csv`` and ``comparison.md`` in ``out``."""
    _write_cells([row.cells() for row in rows], out)


def _write_cells(table: Sequence[dict[str, str]], out: Path) -> None:
    with (out / "comparison.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        for c in table:
            writer.writerow(c)
    heads = ("env", "policy", "mode", "makespan [s]", "× expert", "success", "invalid actions",
             "decisions/s", "training", "target")  # fmt: skip
    lines = ["| " + " | ".join(heads) + " |", "|" + " --- |" * len(heads)]
    for c in table:
        makespan = "no success"
        if c["makespan_mean"]:
            makespan = f"{c['makespan_mean']} ± {c['makespan_std']}"
        training = f"{c['train_steps']} in {c['train_seconds']} s" if c["train_steps"] else ""
        cells: tuple[str, ...] = (c["env"], c["policy"], c["mode"], makespan)
        cells += (c["ratio_to_expert"], c["success_rate"], c["invalid_action_rate"])
        cells += (c["decisions_per_second"],)
        lines.append("| " + " | ".join((*cells, training, c["target"])) + " |")
    (out / "comparison.md").write_text("\n".join(lines) + "\n")


def check_comparison(out: str | Path) -> None:
    """Raise :class:`RunError` unless ``out`` holds a comparison (its ``comparison.csv``)."""
    if not (Path(out) / "comparison.csv").is_file():
        raise RunError(f"{out}: no comparison.csv here (make one with mhandling compare)")


def add_evaluation(out: str | Path, policy: str, ev: Evaluation) -> dict[str, str]:
    """Put ``ev`` (of ``policy``: a name such as ``maskable_ppo``) into the comparison in
    ``out`` (``comparison.csv`` and ``.md``, ``evaluations/<Env>/<policy>[-<mode>].json``),
    replacing the row of the same environment, policy and mode, or placed after that
    environment's rows; its ratio is to the table's expert of the same environment and mode.
    The plot is left as it is (it shows the abstract mode only). Return the row's cells."""
    out = Path(out)
    check_comparison(out)
    env = env_key(ev.env)
    folder = out / "evaluations" / env
    folder.mkdir(parents=True, exist_ok=True)
    ev.write(folder / f"{policy}{'' if ev.mode == 'abstract' else '-' + ev.mode}.json")
    table = read_table(out / "comparison.csv")
    key = (env, policy, ev.mode)
    expert = ev.makespan_mean if policy == "expert" else None
    for r in table:
        if policy != "expert" and (r["env"], r["policy"], r["mode"]) == (env, "expert", ev.mode):
            expert = float(r["makespan_mean"]) if r["makespan_mean"] else None
    ratio = ev.makespan_mean / expert if ev.makespan_mean is not None and expert else None
    target = _target(env, policy, ratio) if ev.mode == "abstract" else ""
    cells = Row(env, policy, ev.mode, ev, ratio, None, None, target).cells()
    at = next((i for i, r in enumerate(table) if (r["env"], r["policy"], r["mode"]) == key), None)
    if at is not None:
        old = table[at]
        cells["train_steps"], cells["train_seconds"] = old["train_steps"], old["train_seconds"]
        table[at] = cells
    else:
        last = max((i for i, r in enumerate(table) if r["env"] == env), default=len(table) - 1)
        table.insert(last + 1, cells)
    _write_cells(table, out)
    return cells


def read_table(path: str | Path) -> list[dict[str, str]]:
    """The rows of a ``comparison.csv``."""
    with Path(path).open(newline="") as f:
        return list(csv.DictReader(f))


def plot(rows: Sequence[Row], path: Path, window: int = 50) -> None:
    """Makespan by policy (top) and learning curves (bottom), one column per environment."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    envs = list(dict.fromkeys(r.env for r in rows))
    fig, axes = plt.subplots(2, len(envs), figsize=(4.2 * len(envs), 7.0), squeeze=False)
    for col, env in enumerate(envs):
        mine = [r for r in rows if r.env == env and r.mode == "abstract"]
        expert = next((r.evaluation.makespan_mean for r in mine if r.policy == "expert"), None)
        ax = axes[0][col]
        names = [r.policy for r in mine]
        means = [r.evaluation.makespan_mean or 0.0 for r in mine]
        stds = [r.evaluation.makespan_std or 0.0 for r in mine]
        colors = ["tab:green" if n == "expert" else "tab:blue" for n in names]
        ax.bar(names, means, yerr=stds, color=colors, capsize=3)
        for x, r in enumerate(mine):
            if r.evaluation.makespan_mean is None:
                ax.text(x, 0, "no\nsuccess", ha="center", va="bottom", fontsize=8)
        ax.set_title(env)
        ax.set_ylabel("makespan [s]")
        ax.tick_params(axis="x", rotation=60)
        for label in ax.get_xticklabels():
            label.set_horizontalalignment("right")
        ax = axes[1][col]
        for r in mine:
            if r.curve is None:
                continue
            data = read_table(r.curve)
            xs = np.array([float(d["timesteps"]) for d in data if d["makespan"]])
            ys = np.array([float(d["makespan"]) for d in data if d["makespan"]])
            if xs.size == 0:
                ax.plot([], [], label=f"{r.policy} (no success)")
                continue
            w = min(window, max(1, ys.size // 4))
            smooth = np.convolve(ys, np.ones(w) / w, mode="valid")
            few = smooth.size < 20
            ax.plot(
                xs[w - 1 :],
                smooth,
                "o-" if few else "-",
                ms=3,
                label=f"{r.policy} ({xs.size} done)",
            )
        if expert is not None:
            ax.axhline(expert, color="tab:green", linestyle="--", label="expert")
        ax.set_xlabel("training steps")
        ax.set_ylabel(f"training makespan [s], moving mean (up to {window})")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
