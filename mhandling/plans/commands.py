"""Merging timed object plans into the command sequence χ (section V of the paper).

:func:`merge_commands` turns the planned objects into commands of *approaches* (moves),
*transfers* (``grasp`` and ``ungrasp``) and lone moves; :func:`step_actions` is THE
step→action rule, and each action keeps its step. :func:`with_steps` gives a plan read from
JSON its steps back; :func:`describe` prints a command. Times in seconds.
See docs/planners.md#merged-commands.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace

from mhandling.errors import PlanFormatError
from mhandling.options import TIME_TOL
from mhandling.planning.domain import Domain
from mhandling.plans.plan import (
    Action,
    ActionType,
    Command,
    ObjectPlan,
    Plan,
    Status,
    Step,
    holds_of,
)


@dataclass(frozen=True)
class _Group:
    key: float  # when it synchronises: a transfer's start; a lone move's end
    order: int  # 0 approach or lone move, 1 transfer
    queue: int  # object index in the queue
    seq: int
    actions: tuple[Action, ...]

    @property
    def start(self) -> float:
        return min(a.start for a in self.actions)

    @property
    def end(self) -> float:
        return max(a.end for a in self.actions)


def merge_commands(domain: Domain, objects: Iterable[ObjectPlan]) -> tuple[Command, ...]:
    """The merged command sequence of the planned objects.

    The actions of each step come from :func:`step_actions`; non-movable end-effectors
    (tables, shelves) get none. The planned start of an empty move is as late as its travel
    time allows; the other actions start at their steps' times. The actions of one command
    run in parallel (the paper's "AND"); the next command begins once they have all ended.
    """
    planned = [o for o in objects if o.status is Status.PLANNED]
    queue = {o.name: i for i, o in enumerate(domain.objects)}
    ees = domain.ee_by_name
    # where each end-effector releases objects, in time order, to find its empty moves
    releases: dict[str, list[tuple[float, str]]] = {}
    for op in planned:
        for h in holds_of(domain.object(op.name).initial.ee, op.name, op.steps):
            if h.release_ws is not None:
                releases.setdefault(h.ee, []).append((h.end, h.release_ws))
    for rel in releases.values():
        rel.sort()

    def empty_move(ee: str, ws: str, take: float) -> tuple[float, float]:
        prev_ws = ees[ee].home
        for t, w in releases.get(ee, ()):
            if t <= take + TIME_TOL:
                prev_ws = w
            else:
                break
        travel = domain.travel_time(ee, prev_ws, ws) if ees[ee].capacity == 1 else 0.0
        return take - travel, take

    groups: list[_Group] = []
    seq = 0
    for op in planned:
        q = queue[op.name]
        for k, step in enumerate(op.steps):
            approach, transfer = step_actions(domain, op.name, op.steps, k, empty_move=empty_move)
            if not step.is_transition:
                if approach:  # a move of its own
                    groups.append(_Group(step.end, 0, q, seq, approach))
                    seq += 1
                continue
            if approach:
                groups.append(_Group(step.start, 0, q, seq, approach))
                seq += 1
            groups.append(_Group(step.start, 1, q, seq, transfer))
            seq += 1
    groups.sort(key=lambda g: (g.end, g.order, g.queue, g.seq))
    commands: list[Command] = []
    current: list[_Group] = []
    for g in groups:
        if current and g.end - current[0].end > TIME_TOL:
            commands.append(_command(len(commands) + 1, current))
            current = []
        current.append(g)
    if current:
        commands.append(_command(len(commands) + 1, current))
    return tuple(commands)


def step_actions(
    domain: Domain,
    name: str,
    steps: Sequence[Step],
    k: int,
    *,
    empty_move: Callable[[str, str, float], tuple[float, float]] | None = None,
    alone: bool = False,
) -> tuple[tuple[Action, ...], tuple[Action, ...]]:
    """THE step->action rule: the actions of step ``k`` of object ``name``'s ``steps``, each
    with ``step=k``, as ``(approach, transfer)``.

    A grasp transition: the approach is one move per movable participant to the workspace
    (the taker's empty move, the giver's move with the object: its displacement step when
    that comes just before, else a move inside the workspace), the transfer is the taker's
    grasp and the giver's ungrasp (an end-effector that is not movable acts only when the
    other is not either). A displacement: its move, or nothing when it leads straight into a
    transfer given by the same end-effector (the approach of that transfer carries it); no
    transfer.

    Args:
        domain: The domain.
        name: The object.
        steps: Its timed steps.
        k: The step.
        empty_move: The planned ``(start, end)`` [s] of an end-effector's empty move
            ``(ee, workspace, take)`` towards an object it takes at ``take`` (default: at
            ``take``).
        alone: The step is carried out by itself (:meth:`Executor.start_step
            <mhandling.sim.execution.executor.Executor.start_step>`): its neighbours are not
            looked at, every participant takes part in the transfer, and moves have no planned
            times.
    """
    ees = domain.ee_by_name
    step = steps[k]
    if not step.is_transition:
        nxt = None if alone or k + 1 >= len(steps) else steps[k + 1]
        if nxt is not None and nxt.is_transition and nxt.source.ee == step.source.ee:
            return (), ()
        times = (0.0, 0.0) if alone else (step.start, step.end)
        move = Action(ActionType.MOVE, step.source.ee, name, step.target.workspace, *times, True, k)
        return (move,), ()
    giver, taker, ws = step.source.ee, step.target.ee, step.source.workspace
    approach: list[Action] = []
    if ees[taker].movable:
        if alone:
            times = (0.0, 0.0)
        elif empty_move is not None:
            times = empty_move(taker, ws, step.start)
        else:
            times = (step.start, step.start)
        approach.append(Action(ActionType.MOVE, taker, name, ws, *times, False, k))
    if ees[giver].movable:
        prev = None if alone or k == 0 else steps[k - 1]
        if alone:
            times = (0.0, 0.0)
        elif prev is not None and not prev.is_transition and prev.source.ee == giver:
            times = (prev.start, prev.end)
        else:
            times = (step.start, step.start)
        approach.append(Action(ActionType.MOVE, giver, name, ws, *times, True, k))
    transfer = []
    if alone or ees[taker].movable or not ees[giver].movable:
        transfer.append(Action(ActionType.GRASP, taker, name, ws, step.start, step.end, step=k))
    if alone or ees[giver].movable or not ees[taker].movable:
        transfer.append(Action(ActionType.UNGRASP, giver, name, ws, step.start, step.end, step=k))
    return tuple(approach), tuple(transfer)


def _command(index: int, groups: list[_Group]) -> Command:
    return Command(index, min(g.start for g in groups), tuple(a for g in groups for a in g.actions))


def with_steps(domain: Domain, plan: Plan) -> Plan:
    """``plan`` with every action knowing its step (:attr:`Action.step`): as it is when they
    do, else (a plan read from JSON) with the steps of its objects' merged commands.

    Raises:
        PlanFormatError: The plan's commands are not those of its objects' steps.
    """
    if all(a.step is not None for c in plan.commands for a in c.actions):
        return plan
    merged = merge_commands(domain, plan.objects)

    def shape(commands: Iterable[Command]) -> list[list[tuple[object, ...]]]:
        return [
            [(a.type, a.ee, a.object, a.workspace, a.loaded) for a in c.actions] for c in commands
        ]

    if shape(merged) != shape(plan.commands):
        raise PlanFormatError(
            plan.scenario, "commands", "they are not the merged commands of the objects' steps"
        )
    commands = tuple(
        replace(
            c,
            actions=tuple(
                replace(a, step=m.step) for a, m in zip(c.actions, mc.actions, strict=True)
            ),
        )
        for c, mc in zip(plan.commands, merged, strict=True)
    )
    return replace(plan, commands=commands)


def describe(command: Command) -> str:
    """The command in words close to the paper's, e.g.
    ``move M1 towards object1 (left_exchange), move KL with object1 to left_exchange``."""
    words = []
    for a in command.actions:
        if a.type is ActionType.MOVE:
            if a.loaded:
                words.append(f"move {a.ee} with {a.object} to {a.workspace}")
            else:
                words.append(f"move {a.ee} towards {a.object} ({a.workspace})")
        elif a.type is ActionType.GRASP:
            words.append(f"grasp {a.object} using {a.ee}")
        else:
            words.append(f"ungrasp {a.object} from {a.ee}")
    return ", ".join(words)
