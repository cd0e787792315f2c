"""Timed plans: steps per object, the merged command sequence, and the plan JSON format.

Format ``mhandling-plan/1`` (see ``schemas/plan.schema.json``)::

    {"format": "mhandling-plan/1", "scenario": ..., "planner": ..., "makespan": s,
     "objects": [{"name", "status": "planned"|"skipped", "reason", "steps": [
                   {"from": state, "to": state, "start": s, "end": s}]}],
     "commands": [{"index", "start", "actions": [{"type", "ee", "object", "workspace"}]}]}

Times are in seconds from the start of the plan.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

from mhandling.errors import PlanFormatError, excerpt
from mhandling.io import jsonout
from mhandling.io.checks import MAX_NUMBER, Reader, check_tree, load_json
from mhandling.planning.domain import Arc, State
from mhandling.planning.timeline import INF, Hold

PLAN_FORMAT = "mhandling-plan/1"


class Status(StrEnum):
    PLANNED = "planned"
    SKIPPED = "skipped"


@dataclass(frozen=True)
class Step:
    """One arc of an object's path, started at ``start`` and ended at ``end`` [s]."""

    source: State
    target: State
    start: float
    end: float

    @property
    def key(self) -> tuple[State, State]:
        return (self.source, self.target)

    @property
    def is_transition(self) -> bool:
        return self.source.ee != self.target.ee

    @classmethod
    def of(cls, arc: Arc, start: float) -> Step:
        return cls(arc.source, arc.target, start, start + arc.duration)

    def to_json(self) -> dict[str, Any]:
        return {
            "from": self.source.to_json(),
            "to": self.target.to_json(),
            "start": _round(self.start),
            "end": _round(self.end),
        }


@dataclass(frozen=True)
class ObjectPlan:
    """The timed path of one object, or the reason it was skipped."""

    name: str
    status: Status
    steps: tuple[Step, ...] = ()
    reason: str | None = None

    @property
    def delivered_at(self) -> float | None:
        """Time [s] the object reaches its goal, ``None`` when skipped."""
        if self.status is not Status.PLANNED:
            return None
        return self.steps[-1].end if self.steps else 0.0

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "status": self.status.value,
            "reason": self.reason,
            "steps": [s.to_json() for s in self.steps],
        }


class ActionType(StrEnum):
    MOVE = "move"
    GRASP = "grasp"
    UNGRASP = "ungrasp"


@dataclass(frozen=True)
class Action:
    """One Cartesian command for one end-effector: move to, grasp or release ``object``.

    ``start`` and ``end`` are the planned times [s]; execution (issue "From graph plan to
    motion") does not run by them, only in the order of the command list.
    """

    type: ActionType
    ee: str
    object: str
    workspace: str
    start: float = 0.0
    end: float = 0.0
    loaded: bool = False  #: a move that carries the object (a displacement step)
    #: index of the step it belongs to in its object's steps (None: not known, e.g. read from
    #: JSON); not written, not compared
    step: int | None = field(default=None, compare=False)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "type": self.type.value,
            "ee": self.ee,
            "object": self.object,
            "workspace": self.workspace,
            "start": _round(self.start),
            "end": _round(self.end),
        }
        if self.type is ActionType.MOVE:
            out["loaded"] = self.loaded
        return out

    def __str__(self) -> str:
        return f"{self.type.value} {self.ee} {self.object} @{self.workspace}"


@dataclass(frozen=True)
class Command:
    """One entry of the merged sequence χ: actions that start together (the paper's "AND")."""

    index: int
    start: float
    actions: tuple[Action, ...]

    def to_json(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "start": _round(self.start),
            "actions": [a.to_json() for a in self.actions],
        }


@dataclass(frozen=True)
class Plan:
    """The plan of a whole queue."""

    scenario: str
    planner: str
    objects: tuple[ObjectPlan, ...]
    commands: tuple[Command, ...] = ()
    extra: dict[str, Any] = field(default_factory=dict, compare=False)
    declared_makespan: float | None = field(default=None, compare=False)  #: as read from JSON

    @property
    def makespan(self) -> float:
        """Time [s] at which the last planned object reaches its goal (0 with none)."""
        times = [o.delivered_at for o in self.objects if o.delivered_at is not None]
        return max(times, default=0.0)

    @property
    def planned(self) -> tuple[ObjectPlan, ...]:
        return tuple(o for o in self.objects if o.status is Status.PLANNED)

    @property
    def skipped(self) -> tuple[ObjectPlan, ...]:
        return tuple(o for o in self.objects if o.status is Status.SKIPPED)

    def object(self, name: str) -> ObjectPlan:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(name)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "format": PLAN_FORMAT,
            "scenario": self.scenario,
            "planner": self.planner,
            "makespan": _round(self.makespan),
        }
        out.update(self.extra)
        out["objects"] = [o.to_json() for o in self.objects]
        out["commands"] = [c.to_json() for c in self.commands]
        return out

    def dump(self, path: str | Path) -> None:
        """Write the plan as strict JSON (:mod:`mhandling.io.jsonout`; the command line writes
        it checked, :func:`mhandling.plans.validate.checked_json`)."""
        jsonout.write(path, self.to_json())


def holds_of(initial_ee: str, name: str, steps: Iterable[Step]) -> list[Hold]:
    """The holds that object ``name``'s timed steps put on end-effectors (rule V2)."""
    out: list[Hold] = []
    holder, start, take_ws, initial = initial_ee, 0.0, None, True
    for step in steps:
        if step.is_transition:
            out.append(Hold(holder, name, start, step.end, take_ws, step.source.workspace, initial))
            holder, start, take_ws, initial = (
                step.target.ee,
                step.start,
                step.source.workspace,
                False,
            )
    out.append(Hold(holder, name, start, INF, take_ws, None, initial))
    return out


def _round(t: float) -> float:
    """Times are written to the microsecond; ``inf`` is not a JSON number."""
    if not math.isfinite(t):
        raise ValueError(f"cannot write a non-finite time {t}")
    return round(t, 6)


# --------------------------------------------------------------------------- reading


def load_plan_json(path: str | Path) -> Plan:
    """Read a ``mhandling-plan/1`` file; raise :class:`PlanFormatError` on malformed input."""
    return plan_from_json(load_json(path, PlanFormatError), str(path))


def plan_from_json(data: Any, source: str) -> Plan:
    """Build a :class:`Plan` from parsed JSON: the limits of
    :func:`~mhandling.io.checks.check_tree`, then every field's type."""
    check_tree(data, source, PlanFormatError)
    r = Reader(source, PlanFormatError, mapping_word="object")
    fail = r.fail
    if not isinstance(data, dict):
        raise fail("top level", "expected an object")
    if data.get("format") != PLAN_FORMAT:
        raise fail(
            "format", f"unknown format tag {excerpt(data.get('format'))}, expected {PLAN_FORMAT!r}"
        )
    r.require(data, "objects", "")
    objects_raw = r.seq(data["objects"], "objects")
    commands_raw = r.seq(data.get("commands", []), "commands")

    def state(v: Any, entry: str) -> State:
        if not isinstance(v, dict) or not all(
            isinstance(v.get(k), str) for k in ("ee", "grasp", "workspace")
        ):
            raise fail(entry, "expected a state {ee, grasp, workspace}")
        return State(
            r.name(v["ee"], f"{entry}.ee"),
            r.name(v["grasp"], f"{entry}.grasp"),
            r.name(v["workspace"], f"{entry}.workspace"),
        )

    def number(v: Any, entry: str) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise fail(entry, f"expected a finite number, got {excerpt(v)}")
        return float(v)

    objects = []
    for i, raw in enumerate(objects_raw):
        entry = f"objects[{i}]"
        if not isinstance(raw, dict) or not isinstance(raw.get("name"), str):
            raise fail(entry, "expected an object with a name")
        name = r.name(raw["name"], f"{entry}.name")
        try:
            status = Status(raw.get("status", "planned"))
        except (ValueError, TypeError):
            raise fail(
                f"{entry}.status",
                f"must be 'planned' or 'skipped', got {excerpt(raw.get('status'))}",
            ) from None
        reason = raw.get("reason")
        if reason is not None:
            reason = r.text(reason, f"{entry} ({name}).reason")
        steps = []
        raw_steps = raw.get("steps", [])
        if not isinstance(raw_steps, list):
            raise fail(f"{entry}.steps", "expected a list")
        for j, st in enumerate(raw_steps):
            sentry = f"{entry} ({name}).steps[{j}]"
            if not isinstance(st, dict):
                raise fail(sentry, "expected an object")
            for key in ("from", "to", "start", "end"):
                if key not in st:
                    raise fail(sentry, f"missing {key!r}")
            steps.append(
                Step(
                    state(st["from"], f"{sentry}.from"),
                    state(st["to"], f"{sentry}.to"),
                    number(st["start"], f"{sentry}.start"),
                    number(st["end"], f"{sentry}.end"),
                )
            )
        objects.append(ObjectPlan(name, status, tuple(steps), reason))
    commands = []
    for i, raw in enumerate(commands_raw):
        entry = f"commands[{i}]"
        if not isinstance(raw, dict) or not isinstance(raw.get("actions"), list):
            raise fail(entry, "expected an object with a list of actions")
        actions = []
        for j, a in enumerate(raw["actions"]):
            aentry = f"{entry}.actions[{j}]"
            if not isinstance(a, dict):
                raise fail(aentry, "expected an object")
            try:
                atype = ActionType(a["type"])
            except (KeyError, ValueError, TypeError):
                raise fail(
                    f"{aentry}.type",
                    f"must be move, grasp or ungrasp, got {excerpt(a.get('type'))}",
                ) from None
            for key in ("ee", "object", "workspace"):
                if not isinstance(a.get(key), str):
                    raise fail(aentry, f"missing {key!r}")
                r.name(a[key], f"{aentry}.{key}")
            actions.append(
                Action(
                    atype,
                    a["ee"],
                    a["object"],
                    a["workspace"],
                    number(a.get("start", 0.0), f"{aentry}.start"),
                    number(a.get("end", 0.0), f"{aentry}.end"),
                    r.flag(a.get("loaded", False), f"{aentry}.loaded"),
                )
            )
        index = r.integer(
            raw.get("index", i + 1), f"{entry}.index", minimum=0, maximum=int(MAX_NUMBER)
        )
        commands.append(
            Command(index, number(raw.get("start", 0.0), f"{entry}.start"), tuple(actions))
        )
    extra = {
        k: v
        for k, v in data.items()
        if k not in {"format", "scenario", "planner", "makespan", "objects", "commands"}
    }
    declared = data.get("makespan")
    return Plan(
        r.text(data.get("scenario", ""), "scenario"),
        r.text(data.get("planner", ""), "planner"),
        tuple(objects),
        tuple(commands),
        extra,
        None if declared is None else number(declared, "makespan"),
    )
