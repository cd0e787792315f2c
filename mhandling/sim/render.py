"""Offscreen pictures of MuJoCo scenes: :func:`render_frame`, :func:`render_png`, :func:`is_blank`.

:func:`ensure_gl` sets ``MUJOCO_GL=egl`` unless it is set. This module calls it before it
imports ``mujoco``, so importing it first in a process is enough; otherwise call
``ensure_gl()`` before the first ``import mujoco``. See docs/scenes.md#rendering.
"""

from __future__ import annotations

import os
import sys

#: MUJOCO_GL values this module knows, in the order the fallback tries them.


def ensure_gl(backend: str = "egl") -> str:
    """Choose MuJoCo's OpenGL backend: set ``MUJOCO_GL=backend`` unless it is set already.

    Call it before the first ``import mujoco`` of the process; afterwards it cannot change the
    backend any more (MuJoCo read the variable when it was imported).

    Returns:
        The backend MuJoCo uses (or will use): the name of the loaded context class's module
        (``egl``, ``osmesa``, ``glfw``, ...) when ``mujoco`` is already imported, else the value
        of ``MUJOCO_GL``.
    """
    os.environ.setdefault("MUJOCO_GL", backend)
    active = active_gl()
    return active if active is not None else os.environ["MUJOCO_GL"]


def active_gl() -> str | None:
    """The OpenGL backend of the imported ``mujoco``: ``egl``, ``osmesa``, ``glfw``, ...

    ``None`` when ``mujoco`` is not imported yet, ``"missing"`` when its backend failed to load.
    """
    gl_context = sys.modules.get("mujoco.rendering.classic.gl_context")
    if gl_context is None:
        return None
    cls = getattr(gl_context, "GLContext", None)
    if cls is None:
        return "disabled"
    module = getattr(cls, "__module__", "")
    if module.startswith("mujoco.") and module.count(".") == 1:
        return module.split(".")[1]
    return "missing"


ensure_gl()

import json  # noqa: E402
import math  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from mhandling.errors import MhandlingError  # noqa: E402
from mhandling.options import GLBackend  # noqa: E402

OVERVIEW_CAMERA = "overview"  #: the camera of generated scenes (see mhandling.sim.scene.names)
VISIBLE_GEOM_GROUPS = (0, 1, 2)  #: geom groups drawn; 3 holds the collision geoms
WORKSPACE_SITE_GROUP = 5  #: site group of the workspace boxes
WORKSPACE_ALPHA = 0.25  #: largest opacity of a drawn workspace box
DEFAULT_AZIMUTH = 135.0  #: free camera of :func:`framing_camera` [deg]
DEFAULT_ELEVATION = -30.0  #: [deg], negative looks down
FRAME_MARGIN = 1.12  #: the framed box is enlarged by this factor on the picture
CHILD_TIMEOUT_S = 120.0  #: time allowed to a child process that renders one frame
_PACKAGE_ROOT = Path(__file__).resolve().parents[2]  # the folder that holds mhandling/

_INSTALL_HINT = (
    "Install one of them: EGL with Mesa, which renders on the CPU (Debian/Ubuntu: "
    "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri; or a GPU vendor's driver), or OSMesa "
    "(Debian/Ubuntu: apt-get install libosmesa6; Fedora: dnf install mesa-libOSMesa); both also "
    "need PyOpenGL (pip install PyOpenGL). Then run with MUJOCO_GL=egl or MUJOCO_GL=osmesa."
)


class RenderError(MhandlingError):
    """A picture cannot be rendered."""


class UnknownCameraError(RenderError, ValueError):
    """The camera asked for is not in the model; ``available`` lists the model's cameras."""

    def __init__(self, camera: str, available: list[str]) -> None:
        self.camera = camera
        self.available = available
        listed = ", ".join(available) if available else "none (the model has no cameras)"
        super().__init__(f"camera {camera!r} is not in the model; available cameras: {listed}")


class GLUnavailableError(RenderError):
    """No OpenGL backend can create an offscreen context: neither EGL nor OSMesa works.

    ``failures`` maps each backend tried to the error it gave.
    """

    def __init__(self, failures: dict[str, str]) -> None:
        self.failures = failures
        tried = "; ".join(f"MUJOCO_GL={name}: {why}" for name, why in failures.items())
        super().__init__(
            f"cannot render offscreen: neither EGL nor OSMesa works here ({tried}). "
            + _INSTALL_HINT
        )


# --------------------------------------------------------------------------- public functions


def render_frame(
    model: mujoco.MjModel,
    data: mujoco.MjData | None = None,
    *,
    camera: str | mujoco.MjvCamera | None = None,
    width: int = 960,
    height: int = 720,
    show_workspaces: bool = False,
) -> np.ndarray:
    """Render one picture of ``model`` in the state ``data``, offscreen.

    When no renderer can be created in this process, the picture is rendered in a child Python
    process with each other backend of :data:`BACKENDS` in turn (the model as an MJB file, the
    full physics state with it).

    Args:
        model: The model; its offscreen framebuffer is enlarged for the call when it is
            smaller than ``width`` x ``height`` (and restored afterwards).
        data: The state to draw, as it is (call :func:`mujoco.mj_forward` after changing
            ``qpos``). ``None``: the ``home`` keyframe when the model has one, else the default
            pose.
        camera: A camera name of the model, an :class:`mujoco.MjvCamera`, or ``None`` for the
            camera ``overview`` when present and otherwise :func:`framing_camera`.
        width, height: Size of the picture [pixels].
        show_workspaces: Also draw the sites of group 5 (workspace boxes), translucent.

    Returns:
        The picture, ``uint8`` of shape ``(height, width, 3)``.

    Raises:
        UnknownCameraError: ``camera`` names no camera of the model.
        GLUnavailableError: Neither EGL nor OSMesa can render here.
    """
    if width < 1 or height < 1:
        raise RenderError(f"picture size must be positive, not {width}x{height}")
    if data is None:
        data = default_data(model)
    cam = resolve_camera(model, data, camera, width / height, show_workspaces)
    failures: dict[str, str] = {}
    try:
        return _render_here(model, data, cam, width, height, show_workspaces)
    except _NoContext as exc:
        failures[f"{active_gl() or os.environ.get('MUJOCO_GL', '')} (this process)"] = str(exc)
    here = active_gl()
    for backend in GLBackend:
        if backend == here:
            continue
        try:
            return _render_in_child(model, data, cam, width, height, show_workspaces, backend)
        except _NoContext as exc:
            failures[backend] = str(exc)
    raise GLUnavailableError(failures)


def render_png(
    model: mujoco.MjModel,
    data: mujoco.MjData | None,
    path: str | os.PathLike[str],
    *,
    camera: str | mujoco.MjvCamera | None = None,
    width: int = 960,
    height: int = 720,
    show_workspaces: bool = False,
) -> Path:
    """Render like :func:`render_frame` and write the picture as a PNG file.

    Missing parent folders are created. Returns the path written.
    """
    pixels = render_frame(
        model, data, camera=camera, width=width, height=height, show_workspaces=show_workspaces
    )
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(pixels).save(out, format="PNG", optimize=True)
    return out


def is_blank(
    image: np.ndarray | str | os.PathLike[str], *, min_colours: int = 16, min_std: float = 2.0
) -> bool:
    """Whether a picture shows nothing: fewer than ``min_colours`` distinct colours, or pixel
    values that hardly vary (standard deviation below ``min_std`` on the 0-255 scale).

    ``image`` is an ``HxWx3`` (or ``HxWx4``, or grey ``HxW``) ``uint8`` array or an image file.
    """
    pixels = _load_pixels(image)
    if pixels.size == 0:
        return True
    return count_colours(pixels) < min_colours or float(pixels.std()) < min_std


def count_colours(image: np.ndarray | str | os.PathLike[str]) -> int:
    """The number of distinct colours in a picture (array or image file)."""
    pixels = _load_pixels(image)
    if pixels.ndim == 2:
        return len(np.unique(pixels))
    rgb = pixels[..., :3].reshape(-1, 3).astype(np.uint32)
    return len(np.unique((rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]))


def camera_names(model: mujoco.MjModel) -> list[str]:
    """The names of the model's cameras, ``#<id>`` for an unnamed one."""
    names = []
    for i in range(model.ncam):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i)
        names.append(name if name else f"#{i}")
    return names


def default_data(model: mujoco.MjModel) -> mujoco.MjData:
    """A fresh state at the ``home`` keyframe when the model has one, with positions computed."""
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    return data


def resolve_camera(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    camera: str | mujoco.MjvCamera | None,
    aspect: float = 4 / 3,
    show_workspaces: bool = False,
) -> mujoco.MjvCamera:
    """The :class:`mujoco.MjvCamera` that :func:`render_frame` uses for ``camera``.

    Raises:
        UnknownCameraError: ``camera`` is a name that is not a camera of the model.
    """
    if isinstance(camera, mujoco.MjvCamera):
        return camera
    if camera is None:
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, OVERVIEW_CAMERA) >= 0:
            camera = OVERVIEW_CAMERA
        else:
            return framing_camera(model, data, aspect=aspect, show_workspaces=show_workspaces)
    cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cam_id < 0:
        raise UnknownCameraError(camera, camera_names(model))
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
    cam.fixedcamid = cam_id
    return cam


def framing_camera(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    *,
    azimuth: float = DEFAULT_AZIMUTH,
    elevation: float = DEFAULT_ELEVATION,
    aspect: float = 4 / 3,
    show_workspaces: bool = False,
) -> mujoco.MjvCamera:
    """A free camera that sees every drawn geom (planes excepted) in the state ``data``.

    The camera looks from ``azimuth`` and ``elevation`` [deg] and stands as close as it can
    while the eight corners of each geom's own bounding box (``model.geom_aabb``), in the
    world, fall inside the picture shrunk by :data:`FRAME_MARGIN`, centred between the
    outermost ones left and right and top and bottom; the field of view is the model's
    ``fovy`` and ``aspect`` is the picture's width over its height. With ``show_workspaces``
    the workspace sites count too. A model with nothing to frame gets MuJoCo's default free
    camera (``model.stat.center``, 1.5 ``model.stat.extent``).
    """
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    corners = _drawn_corners(model, data, show_workspaces)
    if len(corners) == 0:
        mujoco.mjv_defaultFreeCamera(model, cam)
        cam.azimuth, cam.elevation = azimuth, elevation
        return cam
    low, high = corners.min(axis=0), corners.max(axis=0)
    centre = (low + high) / 2
    az, el = math.radians(azimuth), math.radians(elevation)
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    up = np.array([-math.sin(el) * math.cos(az), -math.sin(el) * math.sin(az), math.cos(el)])
    right = np.cross(forward, up)
    # In the camera's axes (x right, y up, z forward), corner i is in the picture when
    # |x_i - cx| <= t_h (z_i - cz) and |y_i - cy| <= t_v (z_i - cz) for the camera at
    # (cx, cy, cz). The closest such camera makes both side planes touch a corner.
    rel = corners - centre
    x, y, z = rel @ right, rel @ up, rel @ forward
    tan_v = math.tan(math.radians(model.vis.global_.fovy) / 2) / FRAME_MARGIN
    tan_h = tan_v * aspect
    rgt, lft = float(np.max(x - tan_h * z)), float(np.max(-x - tan_h * z))
    top, bot = float(np.max(y - tan_v * z)), float(np.max(-y - tan_v * z))
    cz = min(-(rgt + lft) / (2 * tan_h), -(top + bot) / (2 * tan_v))
    eye = centre + (rgt - lft) / 2 * right + (top - bot) / 2 * up + cz * forward
    size = float(np.linalg.norm(high - low))
    distance = max(-cz, 0.05 * size, 1e-3)  # depth of the box's centre seen from the eye
    cam.lookat[:] = eye + distance * forward
    cam.distance = distance
    cam.azimuth = azimuth
    cam.elevation = elevation
    return cam


# --------------------------------------------------------------------------- rendering


class _NoContext(Exception):
    """No OpenGL context could be made (internal: triggers the next backend)."""


def _scene_option(show_workspaces: bool) -> mujoco.MjvOption:
    option = mujoco.MjvOption()
    option.geomgroup[:] = [
        1 if g in VISIBLE_GEOM_GROUPS else 0 for g in range(len(option.geomgroup))
    ]
    option.sitegroup[:] = 0
    if show_workspaces:
        option.sitegroup[WORKSPACE_SITE_GROUP] = 1
    return option


def _fade_workspaces(model: mujoco.MjModel, scene: mujoco.MjvScene) -> None:
    site = int(mujoco.mjtObj.mjOBJ_SITE)
    for i in range(scene.ngeom):
        geom = scene.geoms[i]
        if geom.objtype == site and model.site_group[geom.objid] == WORKSPACE_SITE_GROUP:
            geom.rgba[3] = min(float(geom.rgba[3]), WORKSPACE_ALPHA)


def _open_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """A renderer of the needed size; the model's framebuffer size is restored afterwards."""
    backend = active_gl()
    if (
        backend == "glfw"
        and sys.platform.startswith("linux")
        and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    ):
        # GLFW without a display aborts the whole process instead of raising: do not try
        raise _NoContext(
            "glfw needs a display and there is none (mujoco was imported before MUJOCO_GL was "
            "set: call mhandling.sim.render.ensure_gl() before the first import of mujoco)"
        )
    vis = model.vis.global_
    old = (vis.offwidth, vis.offheight)
    vis.offwidth, vis.offheight = max(old[0], width), max(old[1], height)
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # EGL and OSMesa fail in many ways: ImportError, RuntimeError, ...
        raise _NoContext(f"{type(exc).__name__}: {_first_line(str(exc))}") from exc
    finally:
        vis.offwidth, vis.offheight = old


def _render_here(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    camera: mujoco.MjvCamera,
    width: int,
    height: int,
    show_workspaces: bool,
) -> np.ndarray:
    renderer = _open_renderer(model, width, height)
    with renderer:
        renderer.update_scene(data, camera=camera, scene_option=_scene_option(show_workspaces))
        if show_workspaces:
            _fade_workspaces(model, renderer.scene)
        return renderer.render()


# --------------------------------------------------------------------------- child process

_CAMERA_FIELDS = ("type", "fixedcamid", "trackbodyid", "distance", "azimuth", "elevation")


def _camera_to_json(cam: mujoco.MjvCamera) -> dict[str, Any]:
    out: dict[str, Any] = {name: float(getattr(cam, name)) for name in _CAMERA_FIELDS}
    out["lookat"] = [float(v) for v in cam.lookat]
    out["orthographic"] = int(cam.orthographic)
    return out


def _camera_from_json(spec: dict[str, Any]) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.type = int(spec["type"])
    cam.fixedcamid = int(spec["fixedcamid"])
    cam.trackbodyid = int(spec["trackbodyid"])
    cam.distance = spec["distance"]
    cam.azimuth = spec["azimuth"]
    cam.elevation = spec["elevation"]
    cam.lookat[:] = spec["lookat"]
    cam.orthographic = int(spec["orthographic"])
    return cam


def _render_in_child(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    camera: mujoco.MjvCamera,
    width: int,
    height: int,
    show_workspaces: bool,
    backend: str,
) -> np.ndarray:
    """Render in a fresh Python process with ``MUJOCO_GL=backend`` (see the module text)."""
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    with tempfile.TemporaryDirectory(prefix="mhandling-render-") as tmp:
        folder = Path(tmp)
        mujoco.mj_saveModel(model, str(folder / "model.mjb"), None)
        np.save(folder / "state.npy", state)
        request = {
            "camera": _camera_to_json(camera),
            "width": width,
            "height": height,
            "show_workspaces": show_workspaces,
        }
        (folder / "request.json").write_text(json.dumps(request, allow_nan=False))
        env = dict(os.environ)
        env["MUJOCO_GL"] = backend
        env.pop("PYOPENGL_PLATFORM", None)  # the backend's module sets the matching one
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(_PACKAGE_ROOT), env.get("PYTHONPATH", "")) if p
        )
        code = "import sys, mhandling.sim.render as r; sys.exit(r._child_main(sys.argv[1]))"
        try:
            done = subprocess.run(
                [sys.executable, "-c", code, str(folder)],
                env=env,
                capture_output=True,
                text=True,
                timeout=CHILD_TIMEOUT_S,
                check=False,
            )
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise _NoContext(f"child process failed: {exc}") from exc
        frame = folder / "frame.npy"
        if done.returncode != 0 or not frame.exists():
            why = _last_line(done.stderr) or f"child process exited with status {done.returncode}"
            raise _NoContext(why)
        pixels: np.ndarray = np.load(frame)
    return pixels


def _child_main(folder_name: str) -> int:
    """Entry point of the child process of :func:`_render_in_child`."""
    folder = Path(folder_name)
    request = json.loads((folder / "request.json").read_text())
    model = mujoco.MjModel.from_binary_path(str(folder / "model.mjb"))
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    mujoco.mj_setState(model, data, np.load(folder / "state.npy"), spec)
    mujoco.mj_forward(model, data)
    try:
        pixels = _render_here(
            model,
            data,
            _camera_from_json(request["camera"]),
            int(request["width"]),
            int(request["height"]),
            bool(request["show_workspaces"]),
        )
    except _NoContext as exc:
        print(exc, file=sys.stderr)
        return 3
    np.save(folder / "frame.npy", pixels)
    return 0


# --------------------------------------------------------------------------- helpers


def _drawn_corners(model: mujoco.MjModel, data: mujoco.MjData, show_workspaces: bool) -> np.ndarray:
    """World corners (N x 3) of the bounding boxes of what is drawn, planes excepted."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    parts = []
    geoms = np.flatnonzero(
        np.isin(model.geom_group, VISIBLE_GEOM_GROUPS)
        & (model.geom_type != mujoco.mjtGeom.mjGEOM_PLANE)
        & (model.geom_type != mujoco.mjtGeom.mjGEOM_HFIELD)
    )
    if len(geoms):
        aabb = model.geom_aabb[geoms]
        local = aabb[:, None, :3] + signs[None] * aabb[:, None, 3:]
        xmat = data.geom_xmat[geoms].reshape(-1, 3, 3)
        parts.append(data.geom_xpos[geoms, None, :] + np.einsum("nij,nkj->nki", xmat, local))
    if show_workspaces:
        sites = np.flatnonzero(model.site_group == WORKSPACE_SITE_GROUP)
        if len(sites):
            half = np.array([_site_half_size(model, int(s)) for s in sites])
            local = signs[None] * half[:, None, :]
            xmat = data.site_xmat[sites].reshape(-1, 3, 3)
            parts.append(data.site_xpos[sites, None, :] + np.einsum("nij,nkj->nki", xmat, local))
    if not parts:
        return np.empty((0, 3))
    corners = np.concatenate([p.reshape(-1, 3) for p in parts])
    return corners[np.all(np.isfinite(corners), axis=1)]


def _site_half_size(model: mujoco.MjModel, site: int) -> np.ndarray:
    size = model.site_size[site]
    kind = model.site_type[site]
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.full(3, size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return np.array([size[0], size[0], size[1] + size[0]])
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return np.array([size[0], size[0], size[1]])
    return np.array(size[:3], dtype=float)


def _load_pixels(image: np.ndarray | str | os.PathLike[str]) -> np.ndarray:
    if isinstance(image, np.ndarray):
        return image
    with Image.open(image) as picture:
        return np.asarray(picture.convert("RGB"))


def _first_line(text: str) -> str:
    lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
    return lines[0] if lines else ""


def _last_line(text: str) -> str:
    lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
    return lines[-1] if lines else ""
