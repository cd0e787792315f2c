"""The one planning entry point: :func:`solve` runs every planner and queue order and adds the
plan's lower bound and gap (:func:`annotate_bound`: ``lower_bound`` [s], ``lower_bound_source``
and ``gap`` in the plan's ``extra``); with ``annotate=False`` the plan is the planner's own,
without these fields (the FIFO order then plans the queue once). See docs/planners.md.
"""

from __future__ import annotations

from mhandling.errors import PlanningError
from mhandling.options import Order, Planner
from mhandling.planning.bounds import lower_bound
from mhandling.planning.domain import Domain
from mhandling.planning.order import plan_ordered
from mhandling.planning.planner import Checker, PlanStats, plan_domain
from mhandling.plans.plan import Plan


def solve(
    domain: Domain,
    planner: str = "sipp",
    order: str = "fifo",
    *,
    timing: str = "late",
    time_limit: float | None = None,
    workers: int | None = None,
    checker: Checker | None = None,
    seed: int = 0,
    backend: str = "processes",
    check: bool | None = None,
    annotate: bool = True,
    stats: PlanStats | None = None,
) -> Plan:
    """Plan ``domain`` with ``planner`` in the queue order ``order``, and write the lower bound
    and the gap to it into the plan's ``extra`` (:func:`annotate_bound`).

    Args:
        domain: The factory and its queue.
        planner: ``sipp``, ``paper`` or ``cpsat``.
        order: ``fifo``, ``best`` or ``search`` (``sipp`` and ``paper`` only).
        timing: ``late`` or ``early`` (``sipp`` and ``paper``).
        time_limit: Wall time [s] of order search (default 1) or of CP-SAT (default 30).
        workers: Processes of order search (default 1), or CP-SAT's search workers (default 2).
        checker: Arc checker (``sipp`` and ``paper``).
        seed: Seed of order search.
        backend: ``processes`` or ``ray``, for order search over several workers.
        check: Whether the planner validates its plan before returning it (default: the
            environment variable ``MHANDLING_CHECK_PLANS``,
            :func:`mhandling.plans.validate.checking`).
        annotate: Whether to write the order fields and the lower bound into ``plan.extra``
            (so into its JSON); ``False`` gives the planner's plan as it is (the kinematic runs
            embed it so).
        stats: Filled with the planner's statistics (``sipp`` and ``paper`` in the FIFO order
            without ``annotate`` only: the order search plans through its own queue).

    Raises:
        PlanningError: For an unknown or unsupported combination of options.
        InvalidPlanError: When checking, for an invalid plan (a bug of the planner).
    """
    planner = Planner.parse(planner, PlanningError)
    order = Order.parse(order, PlanningError)
    if planner == "cpsat":
        if order != "fifo":
            raise PlanningError(
                "--order applies to the sipp and paper planners; cpsat chooses the order itself"
            )
        if checker is not None:
            raise PlanningError("the cpsat planner cannot use the kinematic check")
        from mhandling.planning.cpsat import plan_cpsat

        plan = plan_cpsat(
            domain,
            time_limit=30.0 if time_limit is None else time_limit,
            workers=2 if workers is None else workers,
            check=check,
        )
    elif order == "fifo" and not annotate:
        plan = plan_domain(
            domain, planner, checker=checker, timing=timing, stats=stats, check=check
        )
    else:
        plan = plan_ordered(
            domain,
            planner,
            order,
            timing=timing,
            checker=checker,
            time_limit=1.0 if time_limit is None else time_limit,
            seed=seed,
            workers=1 if workers is None else workers,
            backend=backend,
            check=check,
        )
    if annotate:
        annotate_bound(domain, plan)
    return plan


def annotate_bound(domain: Domain, plan: Plan) -> Plan:
    """Write the best known lower bound and the plan's gap to it into ``plan.extra``."""
    lb = lower_bound(domain)
    value, source = lb.value, lb.source
    cp = plan.extra.get("cpsat_bound")
    if (
        plan.planner == "cpsat"
        and isinstance(cp, float)
        and plan.extra.get("exact")
        and (cp > value)
    ):
        value, source = cp, "CP-SAT"
    gap = (plan.makespan - value) / value if value > 0 else 0.0
    plan.extra.update(
        {"lower_bound": round(value, 6), "lower_bound_source": source, "gap": round(gap, 6)}
    )
    return plan
