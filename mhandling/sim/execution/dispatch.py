"""Dispatch: which actions wait for which (see docs/execution.md).

A plan's commands form a *stream*; :class:`Dispatcher` moves a stream's commands into the
queues of their end-effectors. With ``"commands"`` (the paper's rule) a command is dispatched
once every earlier one has started and the end-effectors it names are free; with
``"dependencies"`` (ours) each command is split into its parts that share no end-effector and
no object (:func:`parts`), and a part waits only for the earlier parts that share one with it.
Each end-effector runs its queue in order.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Collection, Iterable, Mapping
from dataclasses import replace

from mhandling.options import Dispatch
from mhandling.plans.plan import Action, ActionType, Command
from mhandling.sim.execution.tasks import ExecutionError, Queued, Task


def moves_empty(a: Action) -> bool:
    """Whether ``a`` is a move towards an object (queued after the same command's other
    actions of its end-effector)."""
    return a.type is ActionType.MOVE and not a.loaded


def parts(items: tuple[Queued, ...]) -> list[tuple[Queued, ...]]:
    """``items`` (one command's actions) in groups linked by a shared end-effector or object,
    in the order of their first action."""
    groups: list[list[Queued]] = []
    keys: list[set[str]] = []
    for q in items:
        mine = {"ee:" + q.action.ee, "obj:" + q.action.object}
        hit = [i for i, k in enumerate(keys) if k & mine]
        if not hit:
            groups.append([q])
            keys.append(mine)
            continue
        first = hit[0]
        groups[first].append(q)
        keys[first] |= mine
        for i in reversed(hit[1:]):  # q joins groups that were apart until now
            groups[first] += groups.pop(i)
            keys[first] |= keys.pop(i)
    return [tuple(sorted(g, key=items.index)) for g in groups]


class Dispatcher:
    """The streams of commands still to dispatch and the queue of every end-effector.

    Args:
        rule: ``"commands"`` or ``"dependencies"`` (:class:`~mhandling.options.Dispatch`).
        end_effectors: The end-effectors of the scene.

    Attributes:
        streams: The commands still to dispatch, one stream per plan or started step.
        queues: Per end-effector, its dispatched actions in order.
        moving: The end-effectors moving at the last dispatch (the command's moves and the
            running trajectories).
        groups: Commands dispatched so far.
    """

    def __init__(self, rule: str, end_effectors: Iterable[str]) -> None:
        self.rule = Dispatch.parse(rule, ExecutionError)
        self.streams: list[deque[tuple[Queued, ...]]] = []
        self.queues: dict[str, deque[Queued]] = {ee: deque() for ee in end_effectors}
        self.moving: set[str] = set()
        self.groups = 0

    def add_plan(self, commands: Iterable[Command], objects: Collection[str] | None) -> None:
        """A stream of a plan's ``commands`` (their actions on ``objects`` only, when given),
        split into independent parts when dispatching by dependencies."""
        out: deque[tuple[Queued, ...]] = deque()
        for c in commands:
            items = tuple(Queued(a) for a in c.actions if objects is None or a.object in objects)
            split = parts(items) if self.rule == "dependencies" else [items]
            out.extend(p for p in split if p)
        self.streams.append(out)

    def add_step(self, commands: Iterable[tuple[Action, ...]]) -> None:
        """A stream of the actions of one step started by itself."""
        self.streams.append(deque(tuple(Queued(a, direct=True) for a in c) for c in commands))

    def drop_step(self, obj: str, k: int) -> None:
        """Drop what is left of step ``k`` of ``obj`` started by itself."""
        for q in self.queues.values():
            for x in [x for x in q if x.direct and x.action.object == obj and x.k == k]:
                q.remove(x)
        self.streams = [
            deque(c for c in s if not any(x.action.object == obj for x in c)) for s in self.streams
        ]

    def clear(self) -> None:
        """Drop every queued and dispatched action (a new plan replaces them)."""
        for q in self.queues.values():
            q.clear()
        self.streams = []

    def busy(self) -> set[str]:
        """The end-effectors with an action queued or still to dispatch."""
        return {ee for ee, q in self.queues.items() if q} | {
            a.action.ee for s in self.streams for c in s for a in c
        }

    def objects(self) -> set[str]:
        """The objects with an action queued or still to dispatch."""
        return {x.action.object for q in self.queues.values() for x in q} | {
            x.action.object for s in self.streams for c in s for x in c
        }

    def waiting(self) -> bool:
        """Whether any action is queued or still to dispatch."""
        return any(self.queues.values()) or any(self.streams)

    def dispatch(self, running: Mapping[str, Task]) -> bool:
        """Move the commands whose end-effectors are all free (none ``running``, none queued)
        into the queues (a stream's commands in order: a command is dispatched once the
        earlier ones have started); whether any was."""
        changed = False
        for stream in self.streams:
            blocked_ees: set[str] = set()  # of earlier commands still waiting (dependencies)
            blocked_objects: set[str] = set()
            waiting: deque[tuple[Queued, ...]] = deque()
            while stream:
                cmd = stream[0]
                ees = {q.action.ee for q in cmd}
                objs = {q.action.object for q in cmd}
                if (
                    ees & blocked_ees
                    or objs & blocked_objects
                    or any(ee in running or self.queues[ee] for ee in ees)
                ):
                    if self.rule == "commands":
                        break
                    blocked_ees |= ees
                    blocked_objects |= objs
                    waiting.append(stream.popleft())
                    continue
                self.groups += 1
                # an end-effector lets go of what it holds before it moves empty towards its
                # next object (the two share a command when that move takes no planned time)
                for q in sorted(cmd, key=lambda q: moves_empty(q.action)):
                    self.queues[q.action.ee].append(replace(q, group=self.groups))
                self.moving = {q.action.ee for q in cmd if q.action.type is ActionType.MOVE} | {
                    ee for ee, task in running.items() if task.traj is not None
                }
                stream.popleft()
                changed = True
            stream.extendleft(reversed(waiting))
        self.streams = [s for s in self.streams if s]
        return changed
