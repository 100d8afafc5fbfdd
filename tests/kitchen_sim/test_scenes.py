"""Every scene file compiles, steps under random control without a MuJoCo warning, and names
everything; the model grasps by friction only (no welds, no adhesion)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import constants as C

SCENES = {"kitchen_scene": C.SCENE_XML, "wx250s_alone": C.ROBOT_ALONE_XML}
NAMED = {
    "body": (mujoco.mjtObj.mjOBJ_BODY, "nbody"),
    "joint": (mujoco.mjtObj.mjOBJ_JOINT, "njnt"),
    "geom": (mujoco.mjtObj.mjOBJ_GEOM, "ngeom"),
    "site": (mujoco.mjtObj.mjOBJ_SITE, "nsite"),
    "camera": (mujoco.mjtObj.mjOBJ_CAMERA, "ncam"),
    "actuator": (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu"),
}


@pytest.fixture(scope="module", params=list(SCENES), ids=list(SCENES))
def model(request) -> mujoco.MjModel:
    path = SCENES[request.param]
    assert path.is_file(), f"{path} is missing"
    return mujoco.MjModel.from_xml_path(str(path))


def test_scene_steps_one_second_of_random_control_without_warnings(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    rng = np.random.default_rng(0)
    low, high = model.actuator_ctrlrange.T
    assert np.all(model.actuator_ctrllimited) and np.all(low < high)
    substeps = int(round(C.CONTROL_PERIOD / model.opt.timestep))
    for i in range(int(round(1.0 / model.opt.timestep))):
        if i % substeps == 0:  # a new uniform target every control period
            data.ctrl[:] = rng.uniform(low, high)
        mujoco.mj_step(model, data)
    assert data.time == pytest.approx(1.0)
    warnings = {mujoco.mjtWarning(i).name: w.number for i, w in enumerate(data.warning) if w.number}
    assert warnings == {}
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))


@pytest.mark.parametrize("kind", list(NAMED))
def test_every_element_has_a_name(model, kind):
    obj, count = NAMED[kind]
    first = 1 if kind == "body" else 0  # the world body
    unnamed = [i for i in range(first, getattr(model, count))
               if not mujoco.mj_id2name(model, obj, i)]
    assert unnamed == [], f"unnamed {kind} ids {unnamed}"


def test_robot_alone_home_keyframe_is_the_kitchen_one():
    alone = mujoco.MjModel.from_xml_path(str(C.ROBOT_ALONE_XML))
    kitchen = mujoco.MjModel.from_xml_path(str(C.SCENE_XML))
    assert alone.nq == 8  # the arm and its two fingers, nothing else
    assert np.array_equal(alone.key("home").qpos, kitchen.key("home").qpos[:8])
    assert np.array_equal(alone.key("home").ctrl, kitchen.key("home").ctrl)


def test_home_keyframe_agrees_with_home_action(model):
    """The keyframe the env resets to is HOME_ACTION (arm in action order, fingers open), and its
    ctrl holds that pose."""
    key = model.key("home")
    q = {model.joint(i).name: key.qpos[model.joint(i).qposadr[0]] for i in range(8)}
    for name, value in zip(C.ACTION_NAMES[:4], C.HOME_ACTION[:4], strict=True):
        assert q[name] == pytest.approx(value, abs=1e-4), name
    assert q["left_finger"] == pytest.approx(C.GRIPPER_OPEN)
    assert q["right_finger"] == pytest.approx(-C.GRIPPER_OPEN)
    assert q["forearm_roll"] == 0 and q["wrist_rotate"] == 0
    for i in range(model.nu):  # each servo's keyframe target is its joint's keyframe angle
        joint = model.joint(int(model.actuator_trnid[i, 0])).name
        assert key.ctrl[i] == pytest.approx(q[joint], abs=1e-4), joint


def test_scene_options_match_the_kitchen(model):
    kitchen = mujoco.MjModel.from_xml_path(str(C.SCENE_XML))
    kitchen = mujoco.MjModel.from_xml_path(str(C.SCENE_XML))
    for field in ("timestep", "integrator", "cone", "impratio", "solver", "tolerance", "iterations",
                  "noslip_iterations"):
        assert getattr(model.opt, field) == getattr(kitchen.opt, field), field
    assert np.allclose(model.opt.gravity, [0, 0, -9.81])


def test_robot_joints_and_actuators_are_the_contract_names(model):
    joints = [model.joint(i).name for i in range(model.njnt)]
    assert joints[:8] == [*C.ARM_JOINTS, *C.FINGER_JOINTS]
    assert [model.actuator(i).name for i in range(model.nu)] == list(C.ACTUATORS)


def test_no_weld_or_connect_only_the_finger_coupling(model):
    """A grasp must hold by friction: the only equality is the joint coupling of the fingers."""
    assert model.neq == 1
    eq = model.eq(0)
    assert eq.name == "finger_coupling"
    assert model.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    joints = {model.joint(int(model.eq_obj1id[0])).name, model.joint(int(model.eq_obj2id[0])).name}
    assert joints == set(C.FINGER_JOINTS)
    weld_like = (mujoco.mjtEq.mjEQ_WELD, mujoco.mjtEq.mjEQ_CONNECT)
    assert not any(model.eq_type[i] in weld_like for i in range(model.neq))


def test_actuators_are_joint_position_servos_without_adhesion(model):
    for i in range(model.nu):
        assert model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT, model.actuator(i).name
        assert model.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_FIXED
        assert model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE  # position servo


def test_kitchen_objects_are_free_bodies_with_mass():
    model = mujoco.MjModel.from_xml_path(str(C.SCENE_XML))
    for name in ("pot", "lid_a", "pan", "plate", "lid_b", "ball"):
        joint = model.joint(f"{name}_free")
        assert model.jnt_type[joint.id] == mujoco.mjtJoint.mjJNT_FREE
        assert model.body(name).mass[0] > 0.005, name
    assert model.body("pan").mass[0] <= 0.15  # DESIGN.md: pan <= 150 g
    occluder = model.geom("occluder_panel")
    assert occluder.contype[0] == 0 and occluder.conaffinity[0] == 0  # seen, never felt
