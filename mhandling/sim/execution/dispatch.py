"""Dispatch: which actions wait for which (see docs/execution.md#dispatch).

:class:`Dispatcher` moves the actions of a plan into the queues of their end-effectors, and
each end-effector runs its queue in order. Three rules (:class:`~mhandling.options.Dispatch`):

- ``"commands"`` (the paper's rule): a plan's commands form a *stream*; a command is
  dispatched once every earlier one has started and the end-effectors it names are free.
- ``"dependencies"``: each command is split into its parts that share no end-effector and no
  object (:func:`parts`), and a part waits only for the earlier parts that share one with it.
- ``"timeline"`` (the default): each action is dispatched on its own once what it depends on
  in the plan is done (:func:`timeline_nodes`): the previous action of its end-effector (in
  the order of the commands), the actions of its object that the plan ends before it starts
  (earlier steps; the approaches of its own step for a transfer), the plan's earlier users of
  its workspace, an arm giver in place before an arm taker approaches, and, for a grasp or
  ungrasp, its transfer partner in place (the two halves are dispatched together). No action
  waits for an unrelated command, nor for the other end-effectors of its command.

Single steps started by themselves (:meth:`add_step`) are dispatched as by the command rule
(by dependencies with ``"dependencies"``), whatever the rule. Times in seconds.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass, replace

from mhandling.options import TIME_TOL, Dispatch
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


@dataclass(frozen=True)
class Node:
    """An action of a timeline dispatch still to dispatch, and what it waits for.

    Attributes:
        item: The action (its ``uid`` numbers it, its ``group`` is its command's).
        deps: The ``uid`` of the actions that must be done before it starts.
        partner: The ``uid`` of the other half of its transfer (-1: none).
    """

    item: Queued
    deps: frozenset[int]
    partner: int = -1

    @property
    def ee(self) -> str:
        return self.item.action.ee


MOVE = ActionType.MOVE


def _phase(q: Queued) -> tuple[int, int]:
    """Where an action stands in its object's handling: its step, then moves before
    transfers."""
    return (q.k, 0 if q.action.type is ActionType.MOVE else 1)


def timeline_nodes(
    commands: Iterable[Command],
    objects: Collection[str] | None,
    uid: int = 0,
    group: int = 0,
    arms: Collection[str] = (),
) -> list[Node]:
    """The actions of ``commands`` (on ``objects`` only, when given) with their plan
    predecessors, numbered from ``uid`` in the order of the end-effectors' queues (the
    commands in order; within one, an end-effector's releases before its empty moves, and an
    object's steps in order). The
    actions of the ``i``-th command get group ``group + i``.

    An action depends on (its end-effector's previous action is its queue's):

    - the actions of its object in an earlier step, or in its own step's approach when it is a
      transfer, that the plan ends before it starts;
    - the actions of other end-effectors in its workspace, in earlier commands: on other
      objects those that the plan ends before it starts (a move: before it arrives), on its
      object those of earlier steps
      (a robot does not come before the plan's previous user of the place has done, and
      a taker not before the giver of the previous step has let go and drawn back);
    - for the empty approach of an arm of ``arms`` to a hand-over from another arm: that arm's
      move into place (the taker plans its motion against the giver in place).

    "Ends before" is within :data:`~mhandling.options.TIME_TOL`. A transfer's ``partner`` is
    the other end-effector's half of it.
    """
    items: list[Queued] = []
    for i, c in enumerate(commands):
        mine = [a for a in c.actions if objects is None or a.object in objects]
        # releases before empty moves, and an object's steps in order (a command may hold
        # an end-effector's transfer of one step and its approach of the next)
        for a in sorted(mine, key=lambda a: (moves_empty(a), a.step or 0, a.type is not MOVE)):
            items.append(Queued(a, group=group + i, uid=uid + len(items)))
    by_object: dict[str, list[Queued]] = {}
    by_ws: dict[str, list[Queued]] = {}
    for q in items:
        by_object.setdefault(q.action.object, []).append(q)
        by_ws.setdefault(q.action.workspace, []).append(q)
    out: list[Node] = []
    for q in items:
        a, phase = q.action, _phase(q)
        same = by_object[a.object]
        deps = {b.uid for b in same if _phase(b) < phase and b.action.end <= a.start + TIME_TOL}
        # a move waits for the earlier users that the plan has done before it arrives
        until = a.end if a.type is MOVE else a.start
        deps |= {
            b.uid
            for b in by_ws[a.workspace]
            if b.uid < q.uid
            and b.action.ee != a.ee
            and (b.k < q.k if b.action.object == a.object else b.action.end <= until + TIME_TOL)
        }
        partner = -1
        if a.type is not ActionType.MOVE:
            partner = next(
                (
                    b.uid
                    for b in same
                    if b.k == q.k and b.action.type is not ActionType.MOVE and b.action.ee != a.ee
                ),
                -1,
            )
        elif not a.loaded and a.ee in arms:
            deps |= {
                b.uid
                for b in same
                if b.k == q.k
                and b.action.type is ActionType.MOVE
                and b.action.loaded
                and b.action.ee in arms
            }
        out.append(Node(q, frozenset(deps), partner))
    return out


def _uid(node: Node) -> int:
    return node.item.uid


class Dispatcher:
    """The streams of commands still to dispatch and the queue of every end-effector.

    Args:
        rule: ``"commands"``, ``"dependencies"`` or ``"timeline"``
            (:class:`~mhandling.options.Dispatch`).
        end_effectors: The end-effectors of the scene.
        arms: Those of them that are arms (their hand-overs between each other are
            approached one after the other, with ``"timeline"``).

    Attributes:
        streams: The commands still to dispatch, one stream per plan or started step (a
            plan's with ``"timeline"``: see ``lines``).
        lines: Per end-effector, its actions of a timeline dispatch still to dispatch, in
            order.
        queues: Per end-effector, its dispatched actions in order.
        moving: The end-effectors moving at the last dispatch (the command's moves and the
            running trajectories).
        groups: Commands dispatched so far (added so far, with ``"timeline"``).
    """

    def __init__(self, rule: str, end_effectors: Iterable[str], arms: Collection[str] = ()) -> None:
        self.rule = Dispatch.parse(rule, ExecutionError)
        self.arms = frozenset(arms)
        self.streams: list[deque[tuple[Queued, ...]]] = []
        self.queues: dict[str, deque[Queued]] = {ee: deque() for ee in end_effectors}
        self.lines: dict[str, deque[Node]] = {ee: deque() for ee in end_effectors}
        self.moving: set[str] = set()
        self.groups = 0
        self._pending: dict[int, Node] = {}  # the nodes of ``lines`` by uid
        #: id() of a dispatched action -> the action (kept, so that its id stays its) and uid
        self._uid_of: dict[int, tuple[Action, int]] = {}
        self._uids = 0

    def add_plan(self, commands: Iterable[Command], objects: Collection[str] | None) -> None:
        """A stream of a plan's ``commands`` (their actions on ``objects`` only, when given),
        split into independent parts when dispatching by dependencies, into actions with
        their predecessors with ``"timeline"``."""
        if self.rule == Dispatch.TIMELINE:
            commands = tuple(commands)
            nodes = timeline_nodes(commands, objects, self._uids, self.groups + 1, self.arms)
            self._uids += len(nodes)
            self.groups += len(commands)
            for n in nodes:
                self.lines[n.ee].append(n)
                self._pending[n.item.uid] = n
            return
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
        for line in self.lines.values():
            line.clear()
        self._pending.clear()
        self.streams = []

    def busy(self) -> set[str]:
        """The end-effectors with an action queued or still to dispatch."""
        return (
            {ee for ee, q in self.queues.items() if q}
            | {a.action.ee for s in self.streams for c in s for a in c}
            | {ee for ee, line in self.lines.items() if line}
        )

    def objects(self) -> set[str]:
        """The objects with an action queued or still to dispatch."""
        return (
            {x.action.object for q in self.queues.values() for x in q}
            | {x.action.object for s in self.streams for c in s for x in c}
            | {n.item.action.object for n in self._pending.values()}
        )

    def waiting(self) -> bool:
        """Whether any action is queued or still to dispatch."""
        return any(self.queues.values()) or any(self.streams) or bool(self._pending)

    def brings(self, ee: str, obj: str, k: int) -> bool:
        """Whether ``ee`` has a move of step ``k`` of ``obj`` still to dispatch (timeline)."""
        return any(
            n.item.action.type is ActionType.MOVE and n.item.action.object == obj and n.item.k == k
            for n in self.lines.get(ee, ())
        )

    def dispatch(self, running: Mapping[str, Task]) -> bool:
        """Move the commands whose end-effectors are all free (none ``running``, none queued)
        into the queues (a stream's commands in order: a command is dispatched once the
        earlier ones have started), and the actions of a timeline dispatch whose predecessors
        are done (:meth:`dispatch_timeline`); whether any was."""
        changed = self.dispatch_timeline(running) if self._pending else False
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
                    if self.rule != Dispatch.DEPENDENCIES:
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

    def dispatch_timeline(self, running: Mapping[str, Task]) -> bool:
        """Queue each end-effector's next action of a timeline dispatch once the end-effector
        is free (nothing ``running``, nothing queued) and the actions it depends on are done
        (neither still to dispatch, nor queued, nor running); the two halves of a transfer
        together, once both may go. Whether any was. When nothing runs, nothing is queued
        and nothing may go (a plan whose order and times disagree), the first action still
        to dispatch goes, so that a run does not stall."""
        sent: list[Node] = []
        progress = True
        while progress:
            progress = False
            busy = self._unfinished(running)
            for line in self.lines.values():
                if not line or not self._may_go(line[0], running, busy):
                    continue
                batch = [line[0]]
                other = self._pending.get(line[0].partner)
                if other is not None:  # its partner is still to dispatch: both go, or none
                    if self.lines[other.ee][0] is not other:
                        continue
                    if not self._may_go(other, running, busy):
                        continue
                    batch.append(other)
                self._send(batch)
                sent += batch
                progress = True
        if not sent and not running and not any(self.queues.values()) and self._pending:
            first = min((line[0] for line in self.lines.values() if line), key=_uid)
            batch = [first]
            other = self._pending.get(first.partner)
            if other is not None and self.lines[other.ee][0] is other:
                batch.append(other)
            self._send(batch)
            sent += batch
        if sent:
            self.moving = {n.ee for n in sent if n.item.action.type is ActionType.MOVE} | {
                ee for ee, task in running.items() if task.traj is not None
            }
        return bool(sent)

    def _unfinished(self, running: Mapping[str, Task]) -> set[int]:
        """The uids of the timeline actions not done: still to dispatch, queued or running."""
        out = set(self._pending)
        out |= {x.uid for q in self.queues.values() for x in q if x.uid >= 0}
        for task in running.values():
            known = self._uid_of.get(id(task.action))
            if known is not None and known[0] is task.action and not task.parking:
                out.add(known[1])
        return out

    def _may_go(self, node: Node, running: Mapping[str, Task], busy: set[int]) -> bool:
        """Whether ``node``'s end-effector is free and its predecessors are done."""
        ee = node.ee
        return ee not in running and not self.queues[ee] and not (node.deps & busy)

    def _send(self, batch: list[Node]) -> None:
        """Queue ``batch`` (the heads of their lines)."""
        for n in batch:
            self.lines[n.ee].popleft()
            del self._pending[n.item.uid]
            self._uid_of[id(n.item.action)] = (n.item.action, n.item.uid)
            self.queues[n.ee].append(n.item)
