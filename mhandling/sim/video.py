"""Videos of executed plans: :class:`VideoRecorder`, fed through the executor's ``on_step`` hook.

Frame ``k`` shows the first control step at or after ``k / fps`` simulated seconds
(:func:`expected_frames`); frames are rendered with one renderer for the whole run and a
shadow map of :data:`SHADOW_SIZE` pixels, and written as H.264 MP4. :func:`frame_sheet` puts
frames of a video on one picture. Call :func:`mhandling.sim.render.ensure_gl` (or import
:mod:`mhandling.sim.render`) before the first ``import mujoco``. See docs/scenes.md#videos.
"""

from __future__ import annotations

from pathlib import Path
from types import TracebackType
from typing import Any

from mhandling.options import TIME_TOL
from mhandling.sim import render  # first: it chooses MUJOCO_GL before mujoco is imported

# isort: split

import imageio.v2 as imageio
import mujoco
import numpy as np

from mhandling.sim.render import RenderError

#: default frames per simulated second
FPS = 10.0
#: default picture size [pixels]
WIDTH, HEIGHT = 640, 480
#: side [pixels] of the shadow map the recorder renders with
SHADOW_SIZE = 1024
#: slack [s] when comparing a step's time with a frame's


class VideoRecorder:
    """Record frames of a scene at ``fps`` frames per simulated second into an MP4 file.

    Use it as a context manager and pass it (it is callable as ``recorder(t, data)``) as
    ``on_step`` of :func:`~mhandling.sim.execution.executor.execute_kinematic`::

        with VideoRecorder(scene.model, "run.mp4") as rec:
            execute_kinematic(scene, plan, on_step=rec)

    Args:
        model: The scene's model (the renderer is made for it).
        path: The MP4 file; missing parent folders are created.
        fps: Frames per simulated second (also the playback rate).
        width, height: Picture size [pixels]; both even (H.264 with ``yuv420p``).
        camera: A camera name, ``None`` for ``overview`` (see
            :func:`~mhandling.sim.render.resolve_camera`).
        shadow_size: Side of the shadow map [pixels] (the model's is restored afterwards).

    Raises:
        RenderError: A size or rate that cannot be encoded.
        UnknownCameraError: ``camera`` is no camera of the model.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        path: str | Path,
        *,
        fps: float = FPS,
        width: int = WIDTH,
        height: int = HEIGHT,
        camera: str | None = None,
        shadow_size: int = SHADOW_SIZE,
    ) -> None:
        if fps <= 0:
            raise RenderError(f"frame rate must be positive, not {fps}")
        if width < 16 or height < 16 or width % 2 or height % 2:
            raise RenderError(f"video size must be even and at least 16x16, not {width}x{height}")
        self.model = model
        self.path = Path(path)
        self.fps = float(fps)
        self.width, self.height = width, height
        self.frames = 0  #: frames written so far
        self.last_time = 0.0  #: simulated time [s] of the last frame written
        self._camera_name = camera
        self._camera: mujoco.MjvCamera | None = None
        self._option = render._scene_option(False)
        self._renderer = self._open(shadow_size)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer: Any = imageio.get_writer(
            self.path,
            format="FFMPEG",
            mode="I",
            fps=self.fps,
            codec="libx264",
            pixelformat="yuv420p",
            macro_block_size=2,
            quality=7,
            ffmpeg_log_level="error",
        )

    def _open(self, shadow_size: int) -> mujoco.Renderer | None:
        quality, vis = self.model.vis.quality, self.model.vis.global_
        old = (quality.shadowsize, vis.offwidth, vis.offheight)
        quality.shadowsize = shadow_size
        vis.offwidth, vis.offheight = self.width, self.height
        try:
            return mujoco.Renderer(self.model, height=self.height, width=self.width)
        except Exception:  # EGL and OSMesa fail in many ways; render_frame falls back
            return None
        finally:
            quality.shadowsize, vis.offwidth, vis.offheight = old

    def __call__(self, t: float, data: mujoco.MjData) -> None:
        """The ``on_step`` hook: write every frame due at simulated time ``t`` [s]."""
        if t + TIME_TOL < self.frames / self.fps:
            return
        pixels = self.render(data)
        while self.frames / self.fps <= t + TIME_TOL:  # a step longer than a frame repeats it
            self._writer.append_data(pixels)
            self.frames += 1
        self.last_time = t

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """One picture of the state ``data``, ``uint8`` of shape ``(height, width, 3)``."""
        if self._camera is None:
            self._camera = render.resolve_camera(
                self.model, data, self._camera_name, self.width / self.height
            )
        if self._renderer is None:
            return render.render_frame(
                self.model, data, camera=self._camera, width=self.width, height=self.height
            )
        self._renderer.update_scene(data, camera=self._camera, scene_option=self._option)
        return self._renderer.render().copy()

    def close(self) -> None:
        """Finish the MP4 file and free the renderer (again: nothing)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def expected_frames(duration: float, fps: float) -> int:
    """Frames that a run of ``duration`` simulated seconds gives at ``fps``."""
    return int(duration * fps + TIME_TOL) + 1


def frame_sheet(
    video: str | Path, out: str | Path, *, count: int = 6, columns: int = 3, fps: float = FPS
) -> list[float]:
    """Write ``count`` frames of ``video``, evenly spread over the run, as one PNG picture of
    ``columns`` columns with the simulated time of each frame; return those times [s].

    Raises:
        RenderError: The video cannot be read or has no frames.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    try:
        with imageio.get_reader(str(video)) as reader:
            frames = [f for f in reader]  # type: ignore[attr-defined]  # length unknown
    except (OSError, ValueError) as exc:
        raise RenderError(f"{video}: cannot read the video ({exc})") from None
    if not frames:
        raise RenderError(f"{video}: the video has no frames")
    picks = np.linspace(len(frames) // (2 * count), len(frames) - 1, count).astype(int)
    rows = -(-count // columns)
    h, w = frames[0].shape[:2]
    fig, axes = plt.subplots(rows, columns, figsize=(4 * columns, 4 * rows * h / w))
    times = [float(k / fps) for k in picks]
    for ax, k, t in zip(np.ravel(axes), picks, times, strict=False):
        ax.imshow(frames[k])
        ax.set_title(f"t = {t:.0f} s", fontsize=10, loc="left")
    for ax in np.ravel(axes):
        ax.axis("off")
    fig.tight_layout(pad=0.3)
    fig.savefig(str(out), dpi=100)
    plt.close(fig)
    return times
