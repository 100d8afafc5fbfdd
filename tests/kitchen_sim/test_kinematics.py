"""Closed-form kinematics of the wx250s against MuJoCo's own forward kinematics."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import constants as C
from kitchen_sim import kinematics

ARM = ("waist", "shoulder", "elbow", "wrist_angle")


@pytest.fixture(scope="module", params=["wx250s_alone", "kitchen_scene"])
def sim(request):
    path = C.ROBOT_ALONE_XML if request.param == "wx250s_alone" else C.SCENE_XML
    model = mujoco.MjModel.from_xml_path(str(path))
    return model, mujoco.MjData(model)


def mujoco_tool(sim, q4: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World position of the `tool` site and its x axis (the finger direction) at arm angles q4."""
    model, data = sim
    mujoco.mj_resetData(model, data)
    for name, value in zip(ARM, q4, strict=True):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    site = model.site(C.TOOL_SITE).id
    return data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3)[:, 0].copy()


def random_configs(n: int, seed: int) -> np.ndarray:
    """Arm angles inside the joint limits, on the elbow-up branch `inverse` returns (r > 0)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = rng.uniform([-2.5, -1.2, -1.2, -1.6], [2.5, 1.3, 1.5, 2.1])
        pos, _ = kinematics.forward(q)
        if math.hypot(pos[0], pos[1]) > 0.1:
            out.append(q)
    return np.array(out)


def test_tool_site_at_zero_pose(sim):
    pos, axis = mujoco_tool(sim, np.zeros(4))
    assert pos[0] == pytest.approx(0.458325, abs=1e-5)
    assert pos[1] == pytest.approx(0.0, abs=1e-5)
    assert pos[2] == pytest.approx(0.36065, abs=1e-5)
    assert np.allclose(axis, [1, 0, 0], atol=1e-9)


def test_closed_form_zero_pose_matches():
    pos, pitch = kinematics.forward(np.zeros(4))
    assert np.allclose(pos, [0.458325, 0.0, 0.36065], atol=1e-5)
    assert pitch == pytest.approx(0.0, abs=1e-9)


def _qid(q: np.ndarray) -> str:
    return np.array2string(q, precision=2)


@pytest.mark.parametrize("q", random_configs(8, seed=1), ids=_qid)
def test_forward_matches_mujoco_site(sim, q):
    truth, axis = mujoco_tool(sim, q)
    pos, pitch = kinematics.forward(q)
    assert np.allclose(pos, truth, atol=1e-6), (pos, truth)
    # the fingers point `pitch` below horizontal
    assert -axis[2] == pytest.approx(math.sin(pitch), abs=1e-6)


@pytest.mark.parametrize("q", random_configs(8, seed=2), ids=_qid)
def test_inverse_of_forward_round_trips(q):
    pos, pitch = kinematics.forward(q)
    back = kinematics.inverse(pos, pitch)
    assert np.allclose(back, q, atol=1e-7), (back, q)


def test_inverse_puts_mujoco_tool_on_target(sim):
    """Closed-form IK checked by MuJoCo: the tool site lands on the target, pointing down."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        r, angle, z = rng.uniform(0.2, 0.42), rng.uniform(-1.2, 1.2), rng.uniform(0.0, 0.2)
        target = np.array([r * math.cos(angle), r * math.sin(angle), z])
        q = kinematics.inverse(target)  # pitch pi/2: straight down
        low = [sim[0].joint(n).range[0] for n in ARM]
        high = [sim[0].joint(n).range[1] for n in ARM]
        assert np.all(q >= low) and np.all(q <= high), q
        pos, axis = mujoco_tool(sim, q)
        assert np.allclose(pos, target, atol=1e-6)
        assert np.allclose(axis, [0, 0, -1], atol=1e-6)


def test_inverse_pointing_down_tilts_only_beyond_reach(sim):
    near = np.array([0.3, 0.0, 0.05])
    assert np.allclose(kinematics.inverse_pointing_down(near), kinematics.inverse(near))
    far = np.array([0.53, 0.0, 0.03])
    with pytest.raises(kinematics.UnreachableError):
        kinematics.inverse(far)
    q = kinematics.inverse_pointing_down(far)
    pos, _ = mujoco_tool(sim, q)
    assert np.allclose(pos, far, atol=1e-6)


def test_unreachable_point_raises_with_a_message():
    with pytest.raises(kinematics.UnreachableError, match="out of reach"):
        kinematics.inverse(np.array([1.5, 0.0, 0.0]))
    with pytest.raises(kinematics.UnreachableError):
        kinematics.inverse_pointing_down(np.array([1.5, 0.0, 0.0]))
