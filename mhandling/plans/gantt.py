"""Gantt charts of plans (``mhandling gantt``): :func:`gantt_chart` draws one row per
end-effector, with the holds of rule V2 as bars in each object's colour and the empty travel
before each hold as hatched bars; :func:`run_gantt_chart` draws a plan above its execution
(``mhandling run --gantt``) with the same rows. Times in seconds.
See docs/planners.md#merged-commands.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PatchCollection
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon, Rectangle

from mhandling.options import TIME_TOL
from mhandling.planning.domain import Domain
from mhandling.planning.timeline import INF, Hold
from mhandling.plans.plan import Plan, Status, holds_of

DPI = 150
WIDTH = 13.0  #: figure width [in]
LEGEND_MAX = 20  #: objects named in the legend at most
PAD = 0.12  #: free space [row units] above and below the lanes of a row
TRAVEL_GREY = "0.6"

Rgb = tuple[float, float, float]


@dataclass(frozen=True)
class _Row:
    """One end-effector's row: its holds, each in a lane, from ``top`` down ``height``."""

    ee: str
    top: float
    height: float
    lanes: int
    holds: tuple[tuple[Hold, int], ...]  # (hold, lane), by start time

    def lane_box(self, lane: int) -> tuple[float, float]:
        """Top and height of a lane [row units]."""
        inner = (self.height - 2 * PAD) / self.lanes
        return self.top + PAD + lane * inner, inner

    def lane_at(self, obj: str, t: float) -> int | None:
        """Lane of the hold of ``obj`` that contains time ``t`` [s]."""
        for h, lane in self.holds:
            if h.object == obj and h.start - TIME_TOL <= t < h.end:
                return lane
        return None


@dataclass
class _Layer:
    """Patches drawn as one collection (fast with thousands of bars)."""

    zorder: float
    hatch: str | None = None
    edge: str = "none"
    patches: list[Rectangle | Polygon] = field(default_factory=list)
    faces: list[Rgb] = field(default_factory=list)

    def add(self, patch: Rectangle | Polygon, face: Rgb) -> None:
        self.patches.append(patch)
        self.faces.append(face)

    def draw(self, ax: Axes) -> None:
        if self.patches:
            ax.add_collection(
                PatchCollection(
                    self.patches,
                    facecolors=self.faces,
                    edgecolors=self.edge,
                    hatch=self.hatch,
                    linewidths=0.5,
                    zorder=self.zorder,
                )
            )


def gantt_chart(plan: Plan, domain: Domain, path: str | Path, *, title: str | None = None) -> None:
    """Draw ``plan`` on ``domain`` as a Gantt chart and write it to ``path`` (PNG, 150 dpi).

    Args:
        plan: The plan, planned and skipped objects alike.
        domain: The domain it was planned on (end-effectors, initial holders, travel times).
        path: The PNG file to write.
        title: First line of the title; scenario, planner and makespan by default.
    """
    makespan = plan.makespan
    names = [op.name for op in plan.objects]
    colour = dict(zip(names, _palette(len(names)), strict=True))
    skipped = {op.name for op in plan.skipped}
    rows = _rows(plan, domain)
    fig = _figure(rows[-1].top + rows[-1].height if rows else 0.0)
    ax = fig.add_subplot()
    _draw(ax, plan, domain, rows, colour, _horizon(plan, domain), makespan)
    ax.set_xlabel("time [s]")
    head = title or f"{plan.scenario}: planner {plan.planner}, makespan {makespan:.1f} s"
    n_skip = len(skipped)
    ax.set_title(
        f"{head}\n{len(names)} objects, {len(names) - n_skip} planned, {n_skip} skipped",
        fontsize=10,
    )
    _legends(fig, names, colour, skipped)
    fig.savefig(path, dpi=DPI, format="png")


def run_gantt_chart(
    plan: Plan,
    executed: Plan,
    domain: Domain,
    path: str | Path,
    *,
    executed_makespan: float,
    title: str | None = None,
) -> None:
    """Draw a plan above its execution, both as Gantt charts on one time axis, and write
    them to ``path`` (PNG, 150 dpi); the title gives the executed/planned makespan ratio. The
    execution's empty travel is not drawn (its bars would be the plan's travel times).

    Args:
        plan: The plan.
        executed: The run as a plan: per object, its arcs with their executed times.
        domain: The domain of both.
        path: The PNG file to write.
        executed_makespan: The run's makespan [s] (its last action's end).
        title: First line of the title; the scenario and the makespans by default.
    """
    names = [op.name for op in plan.objects]
    colour = dict(zip(names, _palette(len(names)), strict=True))
    skipped = {op.name for op in plan.skipped}
    rows = [_rows(plan, domain), _rows(executed, domain)]
    tops = [r[-1].top + r[-1].height if r else 1.0 for r in rows]
    horizon = max(_horizon(plan, domain), executed_makespan, 1.0)
    fig = _figure(sum(tops) + 1.5)
    axes = fig.subplots(2, 1, sharex=True, height_ratios=tops)
    spans = (plan.makespan, executed_makespan)
    panels = zip(axes, (plan, executed), rows, spans, ("planned", "executed"), strict=True)
    for ax, p, r, span, what in panels:
        _draw(ax, p, domain, r, colour, horizon, span, travel_bars=p is plan)
        ax.set_title(f"{what}: makespan {span:.1f} s", fontsize=9, loc="left")
    axes[1].set_xlabel("time [s]")
    ratio = executed_makespan / plan.makespan if plan.makespan > 0 else math.inf
    head = title or (
        f"{plan.scenario}: executed {executed_makespan:.1f} s / planned "
        f"{plan.makespan:.1f} s = {ratio:.2f}"
    )
    fig.suptitle(head, fontsize=10)
    _legends(fig, names, colour, skipped)
    fig.savefig(path, dpi=DPI, format="png")


def _horizon(plan: Plan, domain: Domain) -> float:
    """The time [s] a chart of ``plan`` spans: its makespan (the latest release without one),
    at least 1 s."""
    releases = (o.release for o in domain.objects)
    makespan = plan.makespan
    return max(makespan if makespan > 0 else max(releases, default=0.0), 1.0)


def _figure(top: float) -> Figure:
    """A figure for rows of ``top`` row units in all."""
    fig = Figure(
        figsize=(WIDTH, min(16.0, max(4.0, 2.4 + 0.42 * top))), dpi=DPI, layout="constrained"
    )
    FigureCanvasAgg(fig)
    return fig


def _rows(plan: Plan, domain: Domain) -> list[_Row]:
    """One row per end-effector of ``domain``, with the holds ``plan`` puts on it in lanes."""
    holds: dict[str, list[Hold]] = {e.name: [] for e in domain.end_effectors}
    known = {o.name: o.initial.ee for o in domain.objects}
    for op in plan.objects:  # objects and end-effectors unknown to the domain are left out
        initial = op.steps[0].source.ee if op.steps else known.get(op.name)
        if initial is None:
            continue
        if op.status is Status.PLANNED:
            for h in holds_of(initial, op.name, op.steps):
                holds.get(h.ee, []).append(h)
        else:  # a skipped object stays where it is
            skip = Hold(initial, op.name, 0.0, INF, None, None, initial=True)
            holds.get(initial, []).append(skip)
    rows: list[_Row] = []
    top = 0.0
    for e in domain.end_effectors:
        placed = _lanes(holds[e.name])
        lanes = max((lane for _, lane in placed), default=0) + 1
        height = 1.0 if lanes == 1 else min(3.0, 1.0 + 0.12 * (lanes - 1))
        rows.append(_Row(e.name, top, height, lanes, placed))
        top += height
    return rows


def _draw(
    ax: Axes,
    plan: Plan,
    domain: Domain,
    rows: list[_Row],
    colour: dict[str, Rgb],
    horizon: float,
    makespan: float,
    *,
    travel_bars: bool = True,
) -> None:
    """Draw ``plan``'s ``rows`` on ``ax`` up to ``horizon`` [s], ``makespan`` [s] marked, with
    the planned empty travel before each hold (``travel_bars``)."""
    skipped = {op.name for op in plan.skipped}
    row_of = {r.ee: r for r in rows}
    top = rows[-1].top + rows[-1].height if rows else 1.0
    pale, arrows = _Layer(2), _Layer(3)
    travel = _Layer(2, hatch="////", edge=TRAVEL_GREY)
    for i, row in enumerate(rows):
        if i % 2 == 1:
            ax.axhspan(row.top, row.top + row.height, color="0.95", zorder=0, lw=0)
        for h, lane in row.holds:
            y, height = row.lane_box(lane)
            c = colour[h.object]
            end = min(h.end, horizon)
            bar = Rectangle((h.start, y), end - h.start, height)
            if h.object in skipped:  # few: drawn alone, hatched in the object's colour
                ax.add_patch(
                    Rectangle(
                        (h.start, y),
                        end - h.start,
                        height,
                        fc=_mix(c, 1.0, 0.55),
                        ec=c,
                        hatch="xxx",
                        lw=0.5,
                        zorder=2,
                    )
                )
            else:
                pale.add(bar, _mix(c, 1.0, 0.55))
            if h.end == INF:
                tip = 0.012 * horizon
                arrows.add(Polygon([(end, y), (end + tip, y + height / 2), (end, y + height)]), c)
        e = domain.ee(row.ee)
        if travel_bars and e.movable and e.capacity == 1:
            _add_travel(travel, domain, row)

    moves, transfers = _Layer(4), _Layer(4)
    for op in plan.planned:
        c = colour[op.name]
        for s in op.steps:
            layer, face = (transfers, _mix(c, 0.55, 0.0)) if s.is_transition else (moves, c)
            for ee in {s.source.ee, s.target.ee} & row_of.keys():
                found = row_of[ee].lane_at(op.name, s.start)
                if found is not None:
                    y, height = row_of[ee].lane_box(found)
                    layer.add(Rectangle((s.start, y), s.end - s.start, height), face)
    for layer in (pale, arrows, travel, moves, transfers):
        layer.draw(ax)

    _label_bars(ax, rows, horizon)
    ax.axvline(makespan, color="crimson", ls="--", lw=1.2, zorder=5)
    ax.set_xlim(0.0, horizon * 1.03)
    ax.set_ylim(top, 0.0)
    ax.set_yticks([r.top + r.height / 2 for r in rows])
    ax.set_yticklabels([_row_label(domain, r.ee) for r in rows], fontsize=8)
    ax.tick_params(axis="y", length=0)
    ax.grid(axis="x", color="0.85", lw=0.6)
    ax.set_axisbelow(True)


def _palette(n: int) -> list[Rgb]:
    """``n`` qualitative colours: tab10 up to ten, else tab20 (strong colours first), tab20b and
    tab20c, repeated beyond 60."""
    if n <= 10:
        base = list(colormaps["tab10"].colors)  # type: ignore[attr-defined]
    else:
        tab20 = list(colormaps["tab20"].colors)  # type: ignore[attr-defined]
        base = tab20[0::2] + tab20[1::2]
        for extra in ("tab20b", "tab20c"):
            base += list(colormaps[extra].colors)  # type: ignore[attr-defined]
    return [to_rgb(base[i % len(base)]) for i in range(n)]


def _mix(c: Rgb, scale: float, white: float) -> Rgb:
    """``c`` darkened by ``scale``, then blended with white by ``white`` (0 none, 1 all)."""
    r, g, b = (scale * x for x in c)
    return (r + (1 - r) * white, g + (1 - g) * white, b + (1 - b) * white)


def _lanes(holds: list[Hold]) -> tuple[tuple[Hold, int], ...]:
    """Greedy interval partitioning: each hold goes to the first lane free at its start."""
    free_at: list[float] = []
    out = []
    for h in sorted(holds, key=lambda h: (h.start, h.end, h.object)):
        for lane, t in enumerate(free_at):
            if t <= h.start + TIME_TOL:
                free_at[lane] = h.end
                break
        else:
            lane = len(free_at)
            free_at.append(h.end)
        out.append((h, lane))
    return tuple(out)


def _add_travel(layer: _Layer, domain: Domain, row: _Row) -> None:
    """Empty travel before each hold of a movable end-effector of capacity one."""
    free_ws = domain.ee(row.ee).home
    y, height = row.lane_box(0)
    for h, _ in row.holds:
        if not h.initial and h.take_ws is not None:
            d = domain.travel_time(row.ee, free_ws, h.take_ws)
            if 0 < d < INF:
                layer.add(Rectangle((h.start - d, y + 0.2 * height), d, 0.6 * height), (1, 1, 1))
        free_ws = h.release_ws


def _label_bars(ax: Axes, rows: Sequence[_Row], horizon: float) -> None:
    """Object names (or their number) inside single-lane bars wide enough to hold them."""
    px_per_s = WIDTH * 0.75 * DPI / horizon
    for row in rows:
        if row.lanes != 1:
            continue
        y, height = row.lane_box(0)
        for h, _ in row.holds:
            end = min(h.end, horizon)
            width = (end - h.start) * px_per_s
            label = h.object
            if width < 7 * len(label) + 6:
                label = label.removeprefix("object")
            if width < 7 * len(label) + 6:
                continue
            ax.text(
                0.5 * (h.start + end),
                y + height / 2,
                label,
                ha="center",
                va="center",
                fontsize=6.5,
                color="0.05",
                zorder=6,
                clip_on=True,
            )


def _legends(fig: Figure, names: list[str], colour: dict[str, Rgb], skipped: set[str]) -> None:
    """Objects on the right (the first :data:`LEGEND_MAX`), bar styles below the axes."""
    handles: list[Patch | Line2D] = [
        Patch(
            fc=colour[o],
            ec=colour[o],
            hatch="xxx" if o in skipped else None,
            label=f"{o} (skipped)" if o in skipped else o,
        )
        for o in names[:LEGEND_MAX]
    ]
    if len(names) > LEGEND_MAX:
        rest = names[LEGEND_MAX:]
        n_skip = sum(1 for o in rest if o in skipped)
        more = f"… {len(rest)} more" + (f" ({n_skip} skipped)" if n_skip else "")
        handles.append(Patch(fc="none", ec="none", label=more))
    fig.legend(
        handles=handles,
        loc="outside right upper",
        fontsize=7,
        frameon=False,
        title="objects",
        title_fontsize=8,
    )
    grey: Rgb = (0.45, 0.45, 0.45)
    styles = [
        Patch(fc=_mix(grey, 1.0, 0.55), label="held, waiting"),
        Patch(fc=grey, label="carried to another workspace"),
        Patch(fc=_mix(grey, 0.55, 0.0), label="grasp transition"),
        Patch(fc="white", ec=TRAVEL_GREY, hatch="////", label="empty travel"),
        Line2D([], [], color="crimson", ls="--", label="makespan"),
    ]
    fig.legend(handles=styles, loc="outside lower center", ncol=5, fontsize=7, frameon=False)


def _row_label(domain: Domain, ee: str) -> str:
    e = domain.ee(ee)
    return f"{ee} (×{e.capacity})" if e.capacity > 1 else ee
