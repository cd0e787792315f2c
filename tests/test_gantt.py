"""Gantt charts are written as PNG images with something drawn on them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.image import imread

from mhandling.planning.domain import Domain
from mhandling.planning.generate import line_factory
from mhandling.planning.planner import plan_domain
from mhandling.plans.gantt import gantt_chart


def _colours(path: Path) -> int:
    image = imread(path)
    assert image.ndim == 3 and image.shape[0] > 300 and image.shape[1] > 1000
    rgb = (image[:, :, :3] * 255).astype(np.uint8).reshape(-1, 3)
    return len(np.unique(rgb, axis=0))


def test_chart_of_a_planned_factory(tmp_path: Path) -> None:
    d = line_factory(2, 1, 6, seed=0)
    plan = plan_domain(d)
    out = tmp_path / "gantt.png"
    gantt_chart(plan, d, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _colours(out) > 10


def _with_unreachable_goal(d: Domain, index: int) -> Domain:
    """The domain with object ``index`` unable to reach its goal: arcs into it removed."""
    objs = list(d.objects)
    o = objs[index]
    arcs = tuple(a for a in o.arcs if a.target != o.goal)
    objs[index] = type(o)(o.name, o.release, o.initial, o.goal, arcs, o.type)
    return d.with_objects(objs)


def test_chart_with_a_skipped_object(tmp_path: Path) -> None:
    d = _with_unreachable_goal(line_factory(2, 1, 5, seed=1), 2)
    plan = plan_domain(d)
    assert [o.name for o in plan.skipped] == ["object3"]
    out = tmp_path / "skipped.png"
    gantt_chart(plan, d, out, title="one object skipped")
    assert _colours(out) > 10


def test_chart_of_many_objects_and_of_none(tmp_path: Path) -> None:
    d = line_factory(4, 2, 40, seed=2)
    gantt_chart(plan_domain(d, "paper"), d, tmp_path / "many.png")
    assert _colours(tmp_path / "many.png") > 10
    empty = line_factory(2, 1, 0)
    gantt_chart(plan_domain(empty), empty, tmp_path / "empty.png")
    assert (tmp_path / "empty.png").stat().st_size > 0


def test_chart_of_a_plan_that_does_not_match_its_domain(tmp_path: Path) -> None:
    """Objects the domain does not know are drawn from their steps, or left out when skipped."""
    d = _with_unreachable_goal(line_factory(2, 1, 4, seed=0), 3)
    plan = plan_domain(d)
    smaller = d.with_objects(d.objects[:2])
    gantt_chart(plan, smaller, tmp_path / "mismatch.png")
    assert _colours(tmp_path / "mismatch.png") > 10
