"""Pictures of a handling environment's state (``render_mode`` ``rgb_array`` and ``human``).

:class:`SceneRenderer` draws the scenario's MuJoCo scene with every object at its current
workspace; :class:`SchematicRenderer` draws a grid (workspaces as columns, end-effectors as
rows) for environments without a scene. Both read the tables and decision core they are
given. MuJoCo is imported only when a scene is rendered. See docs/environments.md#rendering.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from mhandling.envs.decision import DecisionCore, Tables
from mhandling.errors import EnvConfigError

if TYPE_CHECKING:
    from mhandling.io.scenario import Scenario

#: Colours of objects (RGB), cycled.
PALETTE = np.array(
    [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [188, 189, 34],
        [23, 190, 207],
    ],
    dtype=np.uint8,
)
SPREAD = 0.08  #: [m] between objects drawn in one workspace


def _progress(core: DecisionCore, i: int) -> float:
    """Fraction of object ``i``'s running arc done (0 when it is not moving)."""
    k = core.running[i]
    if k < 0:
        return 0.0
    ex = next(e for e in reversed(core.history) if e.obj == i)
    span = ex.end - ex.start
    return 1.0 if span <= 0 else min(1.0, max(0.0, (core.t - ex.start) / span))


class SchematicRenderer:
    """Workspaces as columns, end-effectors as rows, objects as squares.

    Args:
        tables: The environment's numbering.
        core: The environment's decision core, read at every frame.
    """

    def __init__(self, tables: Tables, core: DecisionCore) -> None:
        self.tables = tables
        self.core = core

    def frame(self, width: int, height: int) -> np.ndarray:
        """A ``height`` x ``width`` RGB picture of the current state [pixels]."""
        tb = self.tables
        core = self.core
        h, w = height, width
        img = np.full((h, w, 3), 255, dtype=np.uint8)
        cw, ch = w / tb.n_ws, h / tb.n_ee
        for c in range(tb.n_ws + 1):
            img[:, min(w - 1, int(c * cw))] = 200
        for r in range(tb.n_ee + 1):
            img[min(h - 1, int(r * ch))] = 200
        side = max(2, int(min(cw, ch) * 0.3))
        slots: dict[tuple[int, int], int] = {}
        for i in range(tb.n_obj):
            g = core.state[i]
            e, col = float(tb.state_ee[g]), float(tb.state_ws[g])
            k = core.running[i]
            if k >= 0:
                f = _progress(core, i)
                e += f * (tb.act_tgt_ee[k] - tb.act_src_ee[k])
                col += f * (tb.state_ws[tb.act_tgt[k]] - tb.state_ws[tb.act_src[k]])
            cell = (round(e), round(col))
            n = slots.get(cell, 0)
            slots[cell] = n + 1
            x0 = int((col + 0.1) * cw) + (n % 3) * (side + 1)
            y0 = int((e + 0.1) * ch) + (n // 3) * (side + 1)
            img[max(0, y0) : min(h, y0 + side), max(0, x0) : min(w, x0 + side)] = PALETTE[
                i % len(PALETTE)
            ]
        return img

    def render(self, mode: str, width: int, height: int) -> np.ndarray | None:
        """The frame of ``mode`` (``rgb_array`` only), ``width`` x ``height`` [pixels]."""
        if mode == "human":
            raise EnvConfigError("render_mode 'human' needs a scene; this environment has none")
        return self.frame(width, height)

    def close(self) -> None:
        pass


class SceneRenderer:
    """The MuJoCo scene of the scenario with objects at their current workspaces.

    Args:
        scenario: The environment's scenario (its scene is built here).
        tables: The environment's numbering.
        core: The environment's decision core, read at every frame.
    """

    def __init__(self, scenario: Scenario, tables: Tables, core: DecisionCore) -> None:
        from mhandling.sim.render import ensure_gl

        ensure_gl()
        import mujoco

        from mhandling.sim.scene import names
        from mhandling.sim.scene.builder import build_scene

        self.tables = tables
        self.core = core
        self.mujoco = mujoco
        self.scene = build_scene(scenario, check=False)
        self.model = self.scene.model
        self.data = self.scene.data_at_home()
        tb = tables
        self.ws_pos = np.array(
            [self.data.site(names.workspace_site(ws)).xpos.copy() for ws in tb.en.workspaces]
        )
        self.qpos_adr = [
            int(self.model.joint(self.scene.objects[o].joint).qposadr[0]) for o in tb.en.objects
        ]
        self.viewer: Any = None

    def _place(self) -> None:
        tb = self.tables
        core = self.core
        per_ws: dict[int, int] = {}
        for i in range(tb.n_obj):
            g = core.state[i]
            ws = int(tb.state_ws[g])
            pos = self.ws_pos[ws].copy()
            k = core.running[i]
            if k >= 0:
                target = self.ws_pos[tb.state_ws[tb.act_tgt[k]]]
                pos += _progress(core, i) * (target - pos)
            n = per_ws.get(ws, 0)
            per_ws[ws] = n + 1
            pos[0] += SPREAD * n
            adr = self.qpos_adr[i]
            self.data.qpos[adr : adr + 3] = pos
        self.data.eq_active[:] = 0
        self.mujoco.mj_forward(self.model, self.data)

    def render(self, mode: str, width: int, height: int) -> np.ndarray | None:
        """The frame of ``rgb_array`` (``width`` x ``height`` [pixels]), or None after
        showing the state in the viewer (``human``)."""
        self._place()
        if mode == "rgb_array":
            from mhandling.sim.render import render_frame

            return render_frame(self.model, self.data, width=width, height=height)
        if self.viewer is None:
            import mujoco.viewer

            self.viewer = mujoco.viewer.launch_passive(self.model, self.data)
        self.viewer.sync()
        return None

    def close(self) -> None:
        if self.viewer is not None:
            self.viewer.close()
            self.viewer = None


def make_renderer(
    scenario: Scenario | None, tables: Tables, core: DecisionCore
) -> SceneRenderer | SchematicRenderer:
    """A scene renderer when the environment has a scenario, a schematic one otherwise."""
    if scenario is None:
        return SchematicRenderer(tables, core)
    return SceneRenderer(scenario, tables, core)
