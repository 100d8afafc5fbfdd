"""Headless rendering: a backend was chosen, and supersampled renders keep the contract's shapes."""

from __future__ import annotations

import os

import mujoco
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import constants as C
from kitchen_sim import render
from kitchen_sim.scene import load_model


@pytest.fixture(scope="module")
def scene():
    model = load_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    return model, data


def test_backend_is_headless():
    assert render.BACKEND in ("egl", "osmesa")
    assert os.environ["MUJOCO_GL"] == render.BACKEND


@pytest.mark.parametrize("camera", C.CAMERAS)
def test_supersampled_render_has_the_contract_shape(scene, camera):
    model, data = scene
    h, w = C.CAMERA_SHAPES[camera]
    plain, fine = render.CameraRenderer(model, 1), render.CameraRenderer(model, supersample=2)
    try:
        a, b = plain.render(data, camera, h, w), fine.render(data, camera, h, w)
    finally:
        plain.close()
        fine.close()
    assert b.shape == (h, w, 3) and b.dtype == np.uint8
    assert b.std() > 5
    assert np.abs(a.astype(int) - b).mean() < 15  # the same view, anti-aliased


def test_camera_field_of_view_is_the_d435():
    model = load_model()
    for cam in C.CAMERAS:
        assert model.camera(cam).fovy[0] == pytest.approx(C.CAMERA_FOVY)


def test_supersample_below_one_is_rejected(scene):
    with pytest.raises(ValueError, match="supersample"):
        render.CameraRenderer(scene[0], supersample=0)
