"""Failures injected on purpose into an execution, to exercise replanning (Algorithm 2).

:class:`FailureRule` names what fails and when, :class:`FailureInjector` decides for each
motion, :func:`parse_rule` reads a rule from the command line (``ee=M1,after=3``) and
:func:`check_rules` refuses a rule that can never fire. Times in seconds.
See docs/execution.md#failure-rules.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mhandling.errors import MhandlingError
from mhandling.plans.plan import Action, Step

if TYPE_CHECKING:
    from mhandling.planning.domain import Arc, Domain


class FailureSpecError(MhandlingError):
    """A failure rule that cannot be read."""


class FailureRuleError(FailureSpecError):
    """A failure rule that can never fire in its factory: it names an end-effector, object or
    arc the factory does not have, or what no motion can match."""


@dataclass(frozen=True)
class FailureRule:
    """What fails and when.

    Attributes:
        ee: Motions of this end-effector fail (None: any).
        object: Motions for this object fail (None: any).
        arc: Motions for this step fail, written ``"ee/grasp@ws -> ee/grasp@ws"`` (None: any).
        after: The rule applies from this time on [s].
        probability: Chance that a matching motion fails.
        times: How many times the rule fires at most (0: without limit, e.g. a broken robot).
    """

    ee: str | None = None
    object: str | None = None
    arc: str | None = None
    after: float = 0.0
    probability: float = 1.0
    times: int = 1

    def matches(self, action: Action, step: Step, t: float) -> bool:
        """Whether a motion of ``action`` for ``step`` starting at ``t`` is concerned."""
        return (
            t >= self.after
            and (self.ee is None or self.ee == action.ee)
            and (self.object is None or self.object == action.object)
            and (self.arc is None or self.arc == arc_text(step))
        )

    @property
    def breaks_ee(self) -> bool:
        """A rule on an end-effector alone, without limit: that end-effector is out of order."""
        return self.ee is not None and self.object is None and self.arc is None and not self.times

    def __str__(self) -> str:
        parts = [f"{k}={v}" for k in ("ee", "object", "arc") if (v := getattr(self, k))]
        parts.append(f"after={self.after:g}")
        if self.probability != 1.0:
            parts.append(f"probability={self.probability:g}")
        parts.append(f"times={self.times}")
        return ",".join(parts)


def arc_text(step: Step) -> str:
    """How a rule names a step: ``"ee/grasp@ws -> ee/grasp@ws"``."""
    return f"{step.source} -> {step.target}"


class FailureInjector:
    """Decides, with its own seeded generator, whether a motion fails. The executor asks it
    each time it is about to plan a motion; the seed makes a run reproducible."""

    def __init__(self, rules: Iterable[FailureRule] = (), seed: int = 0) -> None:
        self.rules = tuple(rules)
        self.fired = [0] * len(self.rules)
        self.rng = np.random.default_rng(seed)

    def check(self, action: Action, step: Step, t: float) -> FailureRule | None:
        """The rule that makes this motion fail, or None."""
        for i, rule in enumerate(self.rules):
            if rule.times and self.fired[i] >= rule.times:
                continue
            if not rule.matches(action, step, t):
                continue
            if rule.probability < 1.0 and self.rng.random() >= rule.probability:
                continue
            self.fired[i] += 1
            return rule
        return None


def parse_rule(text: str) -> FailureRule:
    """A rule from ``key=value,...`` (keys ``ee``, ``object``, ``arc``, ``after``,
    ``probability``, ``times``), for example ``ee=M1,after=3`` (M1's next motion from t = 3 s
    on fails, once), ``ee=M1,times=0`` (M1 is out of order: all its motions fail) or
    ``object=object2,probability=0.5,times=0`` (every motion for object2 fails with
    probability 0.5).

    Raises:
        FailureSpecError: An unknown key, a bad number, a probability outside [0, 1], a
            negative time or count, or a rule that names nothing.
    """
    fields: dict[str, str] = {}
    for part in (p.strip() for p in text.split(",")):
        key, eq, value = part.partition("=")
        if not eq or not value:
            raise FailureSpecError(f"failure rule {text!r}: {part!r} is not key=value")
        if key not in ("ee", "object", "arc", "after", "probability", "times"):
            raise FailureSpecError(
                f"failure rule {text!r}: unknown key {key!r} "
                "(ee, object, arc, after, probability, times)"
            )
        fields[key] = value
    if not {"ee", "object", "arc"} & fields.keys():
        raise FailureSpecError(f"failure rule {text!r}: name an ee, an object or an arc")
    try:
        after = float(fields.get("after", 0.0))
        probability = float(fields.get("probability", 1.0))
        times = int(fields.get("times", 1))
    except ValueError as e:
        raise FailureSpecError(f"failure rule {text!r}: {e}") from None
    if after < 0 or times < 0 or not 0.0 <= probability <= 1.0:
        raise FailureSpecError(
            f"failure rule {text!r}: after and times must be >= 0, probability in [0, 1]"
        )
    return FailureRule(
        fields.get("ee"), fields.get("object"), fields.get("arc"), after, probability, times
    )


#: at most this many names are listed as known in a message
LISTED = 12


def _known(names: Iterable[str]) -> str:
    names = list(names)
    more = f", ... ({len(names) - LISTED} more)" if len(names) > LISTED else ""
    return ", ".join(names[:LISTED]) + more


def check_rules(rules: Iterable[FailureRule], domain: Domain) -> None:
    """Refuse the rules that can never fire in ``domain``.

    Only movable end-effectors make motions (a taker's move to the object and a giver's or
    carrier's move with it), each for a step of its object's graph whose source or target it
    holds; a rule fires on such motions only.

    Raises:
        FailureRuleError: ``failure rule 'RULE': PROBLEM``, naming the unknown end-effector,
            object or arc with the known ones, an end-effector that makes no motions (a
            table), or why nothing matches (an object whose graph has no arc of that
            end-effector).
    """
    ees = {e.name: e for e in domain.end_effectors}
    objects = {o.name: o for o in domain.objects}
    for rule in rules:

        def fail(problem: str, rule: FailureRule = rule) -> FailureRuleError:
            return FailureRuleError(f"failure rule {str(rule)!r}: {problem}")

        if rule.ee is not None:
            if rule.ee not in ees:
                raise fail(
                    f"unknown end-effector {rule.ee!r} in {domain.scenario} (known: {_known(ees)})"
                )
            if not ees[rule.ee].movable:
                raise fail(
                    f"end-effector {rule.ee!r} is not movable: it makes no motions, so the "
                    f"rule never fires (movable: {_known(e for e in ees if ees[e].movable)})"
                )
        if rule.object is not None and rule.object not in objects:
            raise fail(
                f"unknown object {rule.object!r} in {domain.scenario} (known: {_known(objects)})"
            )
        chosen = [objects[rule.object]] if rule.object is not None else list(objects.values())
        arcs = [a for o in chosen for a in o.arcs]
        if rule.arc is not None:
            arcs = [a for a in arcs if str(a) == rule.arc]
            if not arcs:
                whose = f"{rule.object}'s graph" if rule.object is not None else "any graph"
                example = next((str(a) for o in chosen for a in o.arcs), None)
                raise fail(
                    f"unknown arc {rule.arc!r}: not an arc of {whose} in {domain.scenario}"
                    + (f" (arcs are written like {example!r})" if example else "")
                )
        if not any(_moves(a, rule.ee, ees) for a in arcs):
            mover = rule.ee or "a robot"
            if rule.arc is not None:
                what = f"{mover} makes no motion for arc {rule.arc!r}"
            elif rule.object is not None:
                what = f"{rule.object}'s graph has no arc that {mover} moves"
            else:
                what = f"no object's graph has an arc that {mover} moves"
            raise fail(f"{what}, so the rule never fires")


def _moves(arc: Arc, ee: str | None, ees: dict) -> bool:
    """Whether a motion of ``ee`` (of any end-effector when None) serves ``arc``."""
    holders = {arc.source.ee, arc.target.ee}
    return any(ees[e].movable for e in holders if ee is None or e == ee)
