"""Merging timed object plans into the command sequence χ (section V of the paper).

Each grasp transition of an object becomes a *transfer*: ``grasp`` by the end-effector that
takes the object and ``ungrasp`` by the one that gives it. Each transfer is preceded by an
*approach*: one ``move`` per movable participant towards the common location, the taker's empty
move (from where it last released an object, or from its home) and the giver's move with the
object (its displacement step, or a move inside the workspace when it took the object there).
Displacements that do not lead straight into a transfer are moves of their own.
Non-movable end-effectors (tables, shelves) do nothing and get no actions.

The planned start of an empty move is as late as its travel time allows; the other actions start
at their steps' times. Approaches, transfers and lone moves are ordered by the time at which they
come together (an approach and its transfer at the transfer's start, a lone move at its end);
consecutive ones whose planned intervals overlap run in parallel and form one command, the
paper's "AND"; the next command begins once they have all ended.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from mhandling.options import TIME_TOL
from mhandling.planning.domain import Domain
from mhandling.plans.plan import Action, ActionType, Command, ObjectPlan, Status, holds_of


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
    """The merged command sequence of the planned objects."""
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

    def empty_move(ee: str, obj: str, ws: str, take: float) -> Action:
        prev_ws = ees[ee].home
        for t, w in releases.get(ee, ()):
            if t <= take + TIME_TOL:
                prev_ws = w
            else:
                break
        travel = domain.travel_time(ee, prev_ws, ws) if ees[ee].capacity == 1 else 0.0
        return Action(ActionType.MOVE, ee, obj, ws, take - travel, take)

    groups: list[_Group] = []
    seq = 0
    for op in planned:
        q = queue[op.name]
        steps = op.steps
        for k, step in enumerate(steps):
            if not step.is_transition:
                nxt = steps[k + 1] if k + 1 < len(steps) else None
                if nxt is None or not nxt.is_transition or nxt.source.ee != step.source.ee:
                    move = Action(
                        ActionType.MOVE,
                        step.source.ee,
                        op.name,
                        step.target.workspace,
                        step.start,
                        step.end,
                        loaded=True,
                    )
                    groups.append(_Group(step.end, 0, q, seq, (move,)))
                    seq += 1
                continue
            giver, taker, ws = step.source.ee, step.target.ee, step.source.workspace
            approach: list[Action] = []
            if ees[taker].movable:
                approach.append(empty_move(taker, op.name, ws, step.start))
            if ees[giver].movable:
                prev = steps[k - 1] if k > 0 else None
                if prev is not None and not prev.is_transition and prev.source.ee == giver:
                    approach.append(
                        Action(
                            ActionType.MOVE, giver, op.name, ws, prev.start, prev.end, loaded=True
                        )
                    )
                else:
                    approach.append(
                        Action(
                            ActionType.MOVE, giver, op.name, ws, step.start, step.start, loaded=True
                        )
                    )
            if approach:
                groups.append(_Group(step.start, 0, q, seq, tuple(approach)))
                seq += 1
            transfer = []
            if ees[taker].movable or not ees[giver].movable:
                transfer.append(Action(ActionType.GRASP, taker, op.name, ws, step.start, step.end))
            if ees[giver].movable or not ees[taker].movable:
                transfer.append(
                    Action(ActionType.UNGRASP, giver, op.name, ws, step.start, step.end)
                )
            groups.append(_Group(step.start, 1, q, seq, tuple(transfer)))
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


def _command(index: int, groups: list[_Group]) -> Command:
    return Command(index, min(g.start for g in groups), tuple(a for g in groups for a in g.actions))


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
