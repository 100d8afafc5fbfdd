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


def test_choosing_the_backend_at_import_creates_no_context_and_starts_no_process():
    import subprocess
    import sys

    code = ("import subprocess\n"
            "def refuse(*a, **k): raise AssertionError('a process was started at import')\n"
            "subprocess.run = subprocess.Popen = refuse\n"
            "import kitchen_sim.render as r, mujoco\n"
            "assert r.BACKEND in r.BACKENDS and 'GLContext' in dir(mujoco)\n")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr


def test_a_backend_that_fails_on_the_first_render_says_how_to_fix_it(scene, monkeypatch):
    def no_context(*args, **kwargs):
        raise RuntimeError("no display")

    monkeypatch.setattr(render.mujoco, "Renderer", no_context)
    renderer = render.CameraRenderer(scene[0])  # building it still costs nothing
    with pytest.raises(render.RenderBackendError, match=r"MUJOCO_GL='\w+' cannot create .* no display"):
        renderer.render(scene[1], "top", *C.CAMERA_SHAPES["top"])
