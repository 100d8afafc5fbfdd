"""Headless rendering: choose EGL or OSMesa before MuJoCo loads, then render named cameras.

`MUJOCO_GL` is read once, when `mujoco` is first imported, so `select_backend()` runs when this
module is imported (kitchen_sim imports it before mujoco). An explicit `MUJOCO_GL` wins;
otherwise the first backend whose library loads is chosen, EGL first. Choosing creates no GL
context: whether the backend really works is found out on the first render, which raises
`RenderBackendError` with the fix. `mgu doctor` tries each backend (`probe`).
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys

BACKENDS = ("egl", "osmesa")
# what mujoco accepts in MUJOCO_GL (its gl_context module refuses anything else at import)
KNOWN_MUJOCO_GL = ("egl", "osmesa", "glfw", "glx", "wgl", "cgl", "enable", "enabled", "on", "true", "1",
                   "disable", "disabled", "off", "false", "0")
LIBRARIES = {"egl": ("libEGL.so.1", "libEGL.so"),
             "osmesa": ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")}
INSTALL_HINT = (
    "No headless OpenGL backend works. Install one of:\n"
    "  EGL (Mesa, works without a GPU):  sudo apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri\n"
    "  OSMesa:                           sudo apt-get install libosmesa6\n"
    "then run `mgu doctor`. To force a backend set MUJOCO_GL=egl or MUJOCO_GL=osmesa."
)


FORKED_HINT = (
    "this process was forked from one that had already rendered with EGL, which cannot be used "
    "again after a fork (the new context would hang); start the process with spawn or forkserver, "
    "e.g. gymnasium.make_vec(..., vectorization_mode=\"async\", vector_kwargs={\"context\": \"spawn\"}), "
    "or make the vector env before anything renders")


class RenderBackendError(RuntimeError):
    """Neither EGL nor OSMesa can create an offscreen OpenGL context."""


class _Process:
    """What the GL library knows about this process: the pid that made its first context (a
    forked child inherits the value, and with it its parent's EGL state)."""

    gl_pid: int | None = None


def library_found(backend: str) -> bool:
    """Whether the shared library of `backend` loads (no GL context is created)."""
    for name in LIBRARIES[backend]:
        try:
            ctypes.CDLL(name)
        except OSError:
            continue
        return True
    return False


def probe(backend: str) -> bool:
    """Whether `backend` can create a GL context, tried in a child process.

    A child, because a failed GL init can abort the process; it gets 60 s.
    """
    code = "import mujoco; c = mujoco.GLContext(8, 8); c.make_current(); c.free()"
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    try:
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0


def select_backend() -> str:
    """Set MUJOCO_GL (and PYOPENGL_PLATFORM) to the first backend whose library loads, EGL first.

    An explicit MUJOCO_GL is kept; when no library loads, EGL is set and the first render fails
    with the fix. Once `mujoco` is imported it is too late to choose, and nothing is set.

    Returns:
        The backend, or "" when `mujoco` was imported first without MUJOCO_GL.
    """
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        if chosen.lower().strip() not in KNOWN_MUJOCO_GL:
            raise RenderBackendError(f"MUJOCO_GL={chosen!r} is not a GL backend MuJoCo knows; set MUJOCO_GL=egl "
                                     "or MUJOCO_GL=osmesa (or unset it, and one is chosen), then run `mgu doctor`")
        os.environ.setdefault("PYOPENGL_PLATFORM", chosen if chosen in BACKENDS else "")
        return chosen
    if "mujoco" in sys.modules:  # too late to choose; mujoco picked its default
        return os.environ.get("MUJOCO_GL", "")
    # none found: egl, and the first render fails with the fix
    backend = next((b for b in BACKENDS if library_found(b)), "egl")
    os.environ["MUJOCO_GL"] = backend
    os.environ["PYOPENGL_PLATFORM"] = backend
    return backend


BACKEND = select_backend()

import mujoco  # noqa: E402  (must follow the backend choice)
import numpy as np  # noqa: E402


class CameraRenderer:
    """Renders named cameras of one model to uint8 HWC images, optionally supersampled.

    The GL context is created lazily on the first render, so building an env costs nothing
    until pixels are needed; one MuJoCo renderer per image size serves every camera of that size.

    Args:
        model: the compiled scene.
        supersample: render at `supersample` times the size and area-average down
            (anti-aliasing without MSAA); 1 renders at the final size.
    """

    def __init__(self, model: mujoco.MjModel, supersample: int = 1):
        if supersample < 1:
            raise ValueError(f"supersample must be >= 1, got {supersample}")
        self.model = model
        self.supersample = supersample
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}

    def _renderer(self, height: int, width: int) -> mujoco.Renderer:
        key = (height * self.supersample, width * self.supersample)
        if key not in self._renderers:
            if BACKEND == "egl" and _Process.gl_pid not in (None, os.getpid()):
                raise RenderBackendError(f"MUJOCO_GL='egl': {FORKED_HINT}")
            try:
                self._renderers[key] = mujoco.Renderer(self.model, *key)
            except Exception as exc:  # mujoco raises several types for a missing GL
                raise backend_error(exc) from exc
            _Process.gl_pid = _Process.gl_pid or os.getpid()
        return self._renderers[key]

    def render(self, data: mujoco.MjData, camera: str, height: int, width: int) -> np.ndarray:
        """The view of `camera` as uint8 (height, width, 3).

        Raises:
            RenderBackendError: the backend cannot create a GL context (on a first render).
        """
        renderer = self._renderer(height, width)
        renderer.update_scene(data, camera=camera)
        image = renderer.render()
        s = self.supersample
        if s > 1:
            image = image.reshape(height, s, width, s, 3).mean(axis=(1, 3)).round().astype(np.uint8)
        return image

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()


def backend_error(exc: BaseException) -> RenderBackendError:
    """The error for a backend that failed to create a context: what failed, and the fix."""
    others = [b for b in BACKENDS if b != BACKEND and library_found(b)]
    fix = (f"try MUJOCO_GL={others[0]} (its library is installed), or run `mgu doctor`" if others
           else INSTALL_HINT)
    return RenderBackendError(f"MUJOCO_GL={BACKEND!r} cannot create an offscreen OpenGL "
                              f"context: {exc}\n{fix}")


def gl_info() -> dict[str, str]:
    """GL vendor/renderer/version of the current backend (creates a throwaway context).

    Raises:
        RenderBackendError: the backend cannot create a GL context.
    """
    try:
        ctx = mujoco.GLContext(8, 8)
        ctx.make_current()
    except Exception as exc:  # as in CameraRenderer
        raise backend_error(exc) from exc
    try:
        from OpenGL import GL

        return {k: GL.glGetString(getattr(GL, f"GL_{k.upper()}")).decode()
                for k in ("vendor", "renderer", "version")}
    finally:
        ctx.free()
