"""The kinematic checker (GetFailedConversion) that the planner calls, and whole-plan conversion.

:class:`KinematicChecker` converts the steps of a candidate path in order and returns the
first arc that fails, caching conversions per arc, object type and object pose;
:func:`make_checker`, :func:`convert_plan`, :func:`failed_conversions`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from mhandling.planning.domain import ObjectSpec, State
from mhandling.plans.plan import Plan, Step
from mhandling.sim.grasp.context import _Context, _ctx
from mhandling.sim.grasp.conversion import StepConversion, convert_step
from mhandling.sim.grasp.poses import _pose_in_plan
from mhandling.sim.scene.builder import Scene


@dataclass(frozen=True)
class Rejection:
    """An arc the checker rejected: the object, the arc and the failed conversion."""

    obj: str
    arc: tuple[State, State]
    conversion: StepConversion

    def __str__(self) -> str:
        return f"{self.obj}: {self.arc[0]} -> {self.arc[1]} rejected ({self.conversion.reason})"


@dataclass
class KinematicChecker:
    """GetFailedConversion for :func:`mhandling.planning.planner.plan_domain`: converts the steps
    of a candidate path in order and returns the first failing arc ``(source, target)``, else
    None. Records what it did.

    Attributes:
        scene: The scene.
        cache: Whether conversions are kept per arc, object type and object pose.
        rejections: Every rejected arc, in order.
        calls: Candidate paths checked.
        conversions: Steps converted (cache misses).
        hits: Steps answered from the cache.
        seconds: Wall time spent converting [s], per object.
    """

    scene: Scene
    cache: bool = True
    rejections: list[Rejection] = field(default_factory=list)
    calls: int = 0
    conversions: int = 0
    hits: int = 0
    seconds: dict[str, float] = field(default_factory=dict)
    _cache: dict[tuple[object, ...], StepConversion] = field(default_factory=dict, repr=False)

    def __call__(self, obj: ObjectSpec, steps: tuple[Step, ...]) -> tuple[State, State] | None:
        t0 = time.perf_counter()
        self.calls += 1
        name = self.object_name(obj)
        try:
            for step in steps:
                conv = self.convert(name, step)
                if not conv.ok:
                    self.rejections.append(Rejection(obj.name, step.key, conv))
                    return step.key
            return None
        finally:
            self.seconds[obj.name] = self.seconds.get(obj.name, 0.0) + time.perf_counter() - t0

    def rejected_arcs(self) -> dict[str, list[tuple[State, State]]]:
        """Per object, the arcs rejected so far, in order (what a plan's JSON lists)."""
        out: dict[str, list[tuple[State, State]]] = {}
        for r in self.rejections:
            out.setdefault(r.obj, []).append(r.arc)
        return out

    def convert(self, obj: str, step: Step) -> StepConversion:
        """:func:`convert_step`, through the cache."""
        if not self.cache:
            self.conversions += 1
            return convert_step(self.scene, obj, step)
        ctx = _ctx(self.scene)
        key = self._key(ctx, obj, step)
        hit = self._cache.get(key)
        if hit is not None:
            self.hits += 1
            return dataclasses.replace(hit, obj=obj, step=step, seconds=0.0, cached=True)
        self.conversions += 1
        conv = convert_step(self.scene, obj, step)
        self._cache[key] = conv
        return conv

    @staticmethod
    def _key(ctx: _Context, obj: str, step: Step) -> tuple[object, ...]:
        resting = step.target
        if step.is_transition:
            passive = [s for s in step.key if not ctx.info(s.ee).active]
            resting = passive[-1] if passive else step.source
        pose, _ = _pose_in_plan(ctx, obj, resting, carried=not step.is_transition)
        where = tuple(round(v, 3) for v in pose.position + pose.quaternion)
        return (step.source, step.target, ctx.object_type(obj), ctx.object_model(obj), where)

    def object_name(self, obj: ObjectSpec) -> str:
        """The scene object that stands for ``obj`` (itself, or the first of its type)."""
        if obj.name in self.scene.objects:
            return obj.name
        for o in self.scene.scenario.objects:  # a domain object of a known type
            if obj.type is not None and o.type == obj.type:
                return o.name
        raise KeyError(f"object {obj.name!r} is not in the scene {self.scene.scenario.name!r}")


def make_checker(scene: Scene, *, cache: bool = True) -> KinematicChecker:
    """The checker (GetFailedConversion) to pass as ``plan_domain(domain, checker=...)``."""
    return KinematicChecker(scene, cache)


def convert_plan(scene: Scene, plan: Plan) -> dict[str, list[StepConversion]]:
    """GraphToCartesian for every step of every planned object of ``plan``."""
    checker = make_checker(scene)
    return {o.name: [checker.convert(o.name, s) for s in o.steps] for o in plan.planned}


def failed_conversions(conversions: Mapping[str, Sequence[StepConversion]]) -> list[str]:
    """The failed conversions of :func:`convert_plan`, one line each."""
    return [str(c) for convs in conversions.values() for c in convs if not c.ok]
