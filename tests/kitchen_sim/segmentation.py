"""Which geom each pixel of a renderer's last state shows: the visual tests' ground truth."""

from __future__ import annotations

import mujoco
import numpy as np

from kitchen_sim import constants as C


def geom_per_pixel(views, camera: str) -> np.ndarray:
    """Geom id per pixel of `views`' last rendered state from `camera` (-1: background)."""
    h, w = C.CAMERA_SHAPES[camera]
    r = mujoco.Renderer(views.model, h, w)
    try:
        r.enable_segmentation_rendering()
        r.update_scene(views.data, camera=camera)
        seg = r.render()
    finally:
        r.close()
    return np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
