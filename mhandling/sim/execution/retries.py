"""Failures by kind: how a failed motion is retried before it removes arcs.

A motion that cannot be planned, or that an injected failure makes fail, is first tried again
at once with the :class:`Attempt` list of :func:`attempts` (other seeds of the motion planner,
and at last RRT* instead of RRT-Connect for arms). A failure that a retry gets past is
*transient*; one that every attempt meets is *persistent* and only then replanned with its arc
removed (Algorithm 2); an end-effector out of order (an injected ``ee=...`` rule without limit)
is *out of order* at once, without retries. See docs/execution.md (Failures by kind).
"""

from __future__ import annotations

from dataclasses import dataclass

from mhandling.sim.motion.arm import Planner

#: a retry planned the motion: the run went on, nothing removed
TRANSIENT = "transient"
#: every attempt failed: the arc is removed and the object replanned
PERSISTENT = "persistent"
#: the end-effector is out of order: its arcs are removed and everything replanned
OUT_OF_ORDER = "out_of_order"
#: the kinds of failure, in the run report's words
KINDS = (TRANSIENT, PERSISTENT, OUT_OF_ORDER)

#: retries of a failed motion before it is persistent
MOTION_RETRIES = 2
#: seed offset of each retry (the planners' own retries use the seeds just above theirs)
SEED_STRIDE = 1000


@dataclass(frozen=True)
class Attempt:
    """How one attempt plans a motion.

    Attributes:
        index: 0 for the first attempt, then 1, 2, ... for the retries.
        seed: Seed of the motion planner.
        arm_planner: The OMPL planner of an arm's motion (mobile robots use RRT-Connect).
    """

    index: int
    seed: int
    arm_planner: Planner = "rrtconnect"


def attempts(seed: int, retries: int = MOTION_RETRIES) -> list[Attempt]:
    """The first attempt with ``seed``, then ``retries`` retries, each with another seed:
    RRT-Connect, and RRT* for the last one."""
    out = [Attempt(i, seed + SEED_STRIDE * i) for i in range(retries + 1)]
    if retries > 0:
        out[-1] = Attempt(retries, out[-1].seed, "rrtstar")
    return out
