"""The privileged layout targets (`kitchen_sim.layout_targets`) land on their objects in the images."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from kitchen_sim import constants as C
from kitchen_sim.dataset import write_episode
from kitchen_sim.layout_targets import LAYOUT_DIM, LAYOUT_NAMES, OBJECTS, episode_layout_targets, layout_from_qpos
from kitchen_sim.recording import record_episode
from kitchen_sim.scene import SceneIndex


def project(model, data, camera: str, point: np.ndarray, height: int, width: int) -> tuple[float, float]:
    """Pixel (column, row) of a world point in a pinhole camera (MuJoCo: looks down -z, y up)."""
    cam = model.camera(camera).id
    local = data.cam_xmat[cam].reshape(3, 3).T @ (point - data.cam_xpos[cam])
    f = (height / 2) / math.tan(math.radians(model.cam_fovy[cam]) / 2)
    return width / 2 + f * local[0] / -local[2], height / 2 - f * local[1] / -local[2]


@pytest.fixture(scope="module")
def episode_file(tmp_path_factory, env_pool):
    ep = record_episode("ball_transport", 7, envs=env_pool)
    return write_episode(tmp_path_factory.mktemp("targets"), ep), ep


def test_targets_have_the_documented_columns(episode_file):
    path, ep = episode_file
    targets = episode_layout_targets(path)
    assert targets.shape == (len(ep.action), LAYOUT_DIM) == (C.EPISODE_STEPS, 14)
    assert len(LAYOUT_NAMES) == 14
    np.testing.assert_allclose(np.hypot(targets[:, 12], targets[:, 13]), 1.0, atol=1e-5)
    ball = LAYOUT_NAMES.index("ball_x")
    assert np.linalg.norm(targets[-1, ball:ball + 2] - targets[0, ball:ball + 2]) > 0.05  # carried
    with pytest.raises(ValueError, match="qpos must be"):
        layout_from_qpos(np.zeros((3, 5)))


@pytest.mark.parametrize("name", ["ball", "lid_a", "lid_b", "pan"])  # the lids cover the pot and plate
def test_targets_land_on_the_object_in_the_top_image_within_a_pixel(episode_file, name):
    path, ep = episode_file
    targets = episode_layout_targets(path)
    model = mujoco.MjModel.from_xml_path(str(C.SCENE_XML))
    data = mujoco.MjData(model)
    index = SceneIndex.build(model)
    data.qpos[:] = ep.sim_qpos[0]
    data.qpos[index.arm_qpos[0]] = math.pi  # the arm turned away: at home it hides part of lid A
    mujoco.mj_forward(model, data)
    h, w = C.CAMERA_SHAPES["top"]
    column = 2 * OBJECTS.index(name)
    # the targets are (x, y); the projection needs a height: the centre of a sphere, else the top
    # face of the object's widest geom (what the camera above sees)
    body_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == index.body[name]]
    widest = max(body_geoms, key=lambda g: model.geom_size[g][0])
    top_face = model.geom_size[widest][1] if model.geom_type[widest] != mujoco.mjtGeom.mjGEOM_SPHERE else 0.0
    z = data.geom_xpos[widest][2] + top_face
    col, row = project(model, data, "top", np.array([*targets[0, column:column + 2], z]), h, w)
    with mujoco.Renderer(model, h, w) as renderer:  # which pixels show the object's own geoms
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, camera="top")
        seg = renderer.render()
    ids = seg[..., 0] * (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))
    mine = np.isin(ids, body_geoms)
    assert mine.sum() >= 2, f"{name} is not visible in the top view"
    rows, cols = np.nonzero(mine)
    assert abs(cols.mean() + 0.5 - col) <= 1.0 and abs(rows.mean() + 0.5 - row) <= 1.0, (name, col, row)
    if name == "ball":  # and the stored RGB image shows the yellow ball there
        r, g, b = ep.images["top"][0][int(row), int(col)].astype(int)
        assert r > b + 60 and g > b + 30, (r, g, b)
