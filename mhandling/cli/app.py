"""The ``mhandling`` command line: the typer app, its commands in the order of ``--help``, and
:func:`main`, the entry point.

INPUT is a bundled scenario name (``mhandling scenarios``), a scenario YAML file, a compiled
configuration database (``.db``) or a domain JSON file. Bad input ends with one line naming the
file, the entry and the problem, and exit status 2; ``validate`` exits with 1 for a plan that
breaks a rule, ``run`` when an object is not delivered or something collided, ``evaluate`` and
``rollout`` when no episode finished and ``compare`` when the expert finished none (after
writing their output, with the reason as one line on stderr).
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import typer

from mhandling.cli import doctor, env, plan, sim
from mhandling.cli.bench import bench_app
from mhandling.cli.common import err
from mhandling.errors import InvalidPlanError, MhandlingError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Multi-object handling by heterogeneous robots: plan factory queues, validate and "
    "chart plans; build, render and run scenes in MuJoCo; Gymnasium environments: record "
    "rollouts, train and evaluate RL baselines; benchmarks; and a doctor that checks the "
    "installation.",
    pretty_exceptions_enable=False,
)
app.add_typer(bench_app, name="bench")
#: the commands, in the order of ``mhandling --help``; each is named after its function
#: (``compile_`` is ``compile``)
COMMANDS: tuple[Callable[..., None], ...] = (
    plan.scenarios,
    plan.graph,
    plan.compile_,
    plan.plan,
    plan.validate,
    plan.gantt,
    sim.scene,
    sim.render,
    sim.run,
    sim.reach,
    env.rollout,
    env.train,
    env.evaluate,
    env.compare,
    doctor.doctor,
)
for command in COMMANDS:
    app.command(command.__name__.rstrip("_"))(command)


def main() -> None:
    """Entry point: typed errors become one line on stderr and exit status 2 (1 for a plan
    that a planner's self-check rejects); usage errors are reported by the command-line
    parser, also with status 2."""
    try:
        app()
    except InvalidPlanError as exc:  # a planner's own bug, not bad input: like validate's exit 1
        err.print(f"error: {exc}", highlight=False, markup=False, soft_wrap=True)
        sys.exit(1)
    except MhandlingError as exc:
        err.print(f"error: {exc}", highlight=False, markup=False, soft_wrap=True)
        sys.exit(2)
    except Exception as exc:  # Gymnasium's own errors (an unknown id) are bad input too
        from gymnasium.error import Error as GymError

        if not isinstance(exc, GymError):
            raise
        err.print(f"error: {exc}", highlight=False, markup=False, soft_wrap=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
