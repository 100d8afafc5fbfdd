"""Named physical queries and the actuation of one control step, over a MuJoCo model and data."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.layout import Layout
from kitchen_sim.scene import SceneIndex

OBJECTS = ("pot", "lid_a", "pan", "plate", "lid_b", "ball")
REST_LINEAR_SPEED = 0.02  # m/s: below this (and REST_ANGULAR_SPEED) an object is at rest
REST_ANGULAR_SPEED = 0.5  # rad/s
OCCLUDER_DISTANCE = 0.25  # m in front of the lens: hides the middle of that view only
OCCLUDER_HIDDEN = (0.3, 0.0, -2.0)  # where the occluder waits, under the counter


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


class KitchenPhysics:
    """The simulator state of one env and the questions tasks and experts ask of it."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.data = mujoco.MjData(model)
        self.index = SceneIndex.build(model)
        self.substeps = int(round(C.CONTROL_PERIOD / model.opt.timestep))
        self._object_geoms = {
            name: frozenset(np.flatnonzero(model.geom_bodyid == self.index.body[name]).tolist())
            for name in OBJECTS
        }
        robot_root = model.body(C.ROBOT_ROOT_BODY).id
        self._robot_geoms = frozenset(np.flatnonzero(model.body_rootid[model.geom_bodyid] == robot_root).tolist())
        self._target = np.zeros(len(C.ACTION_NAMES))

    # ----------------------------------------------------------------- reset and actuation
    def reset(self, layout: Layout) -> None:
        """Home pose, objects placed by `layout`, the occluder hidden, everything at rest."""
        m, d, ix = self.model, self.data, self.index
        mujoco.mj_resetDataKeyframe(m, d, ix.home_key)
        place = {
            "pot": (layout.pot, layout.yaws["pot"]),
            "pan": (layout.pan, layout.pan_yaw),
            "plate": (layout.plate, layout.yaws["plate"]),
            "ball": (layout.ball, layout.yaws["ball"]),
            "lid_a": ((layout.pot[0] + layout.lid_a_offset[0], layout.pot[1] + layout.lid_a_offset[1]),
                      layout.yaws["lid_a"]),
            "lid_b": ((layout.plate[0] + layout.lid_b_offset[0], layout.plate[1] + layout.lid_b_offset[1]),
                      layout.yaws["lid_b"]),
        }
        for name, ((x, y), yaw) in place.items():
            a = ix.free_qpos[name]
            d.qpos[a:a + 3] = (x, y, m.qpos0[a + 2])
            d.qpos[a + 3:a + 7] = _yaw_quat(yaw)
        d.qvel[:] = 0
        d.mocap_pos[ix.occluder_mocap] = OCCLUDER_HIDDEN
        d.mocap_quat[ix.occluder_mocap] = (1.0, 0.0, 0.0, 0.0)
        self._target = d.ctrl[ix.action_actuators].copy()
        mujoco.mj_forward(m, d)

    def step(self, action: np.ndarray) -> None:
        """Run one control period (`substeps` MuJoCo steps) toward the joint targets `action`.

        The targets ramp linearly from the previous ones to `action` over the first TARGET_RAMP of
        the period, as the real arm's time-profiled position mode does, then hold; forearm_roll
        and wrist_rotate stay at FIXED_JOINTS.
        """
        m, d, ix = self.model, self.data, self.index
        start = self._target
        ramp = max(1, int(self.substeps * C.TARGET_RAMP))
        for name, act_id in ix.fixed_actuators.items():
            d.ctrl[act_id] = C.FIXED_JOINTS[name]
        for i in range(self.substeps):
            f = min(1.0, (i + 1) / ramp)
            d.ctrl[ix.action_actuators] = start + (action - start) * f
            mujoco.mj_step(m, d)
        self._target = np.array(action, dtype=np.float64)

    def place_occluder(self, camera: str, distance: float = OCCLUDER_DISTANCE) -> None:
        """Put the occluder panel `distance` (m) in front of a fixed camera, facing it.

        Raises:
            ValueError: `camera` moves with a body (the hand camera).
        """
        m, d = self.model, self.data
        cam = m.camera(camera)
        if cam.bodyid[0] != 0:
            raise ValueError(f"the occluder can only stand in front of a fixed camera, not {camera!r}")
        mocap = self.index.occluder_mocap
        d.mocap_pos[mocap] = d.cam_xpos[cam.id] - distance * d.cam_xmat[cam.id].reshape(3, 3)[:, 2]
        mujoco.mju_mat2Quat(d.mocap_quat[mocap], d.cam_xmat[cam.id])
        mujoco.mj_forward(m, d)

    def is_unstable(self) -> bool:
        """True when the state holds NaN/inf or MuJoCo flagged a divergence.

        MuJoCo resets the data to qpos0 when it finds a bad qpos/qvel/qacc (the state then looks
        finite again), so its three warning counters are checked, not only the state.
        """
        d = self.data
        W = mujoco.mjtWarning
        bad = any(d.warning[w].number > 0
                  for w in (W.mjWARN_BADQPOS, W.mjWARN_BADQVEL, W.mjWARN_BADQACC))
        return bool(bad or not np.all(np.isfinite(d.qpos)) or not np.all(np.isfinite(d.qvel)))

    # ----------------------------------------------------------------- queries
    def arm_state(self) -> np.ndarray:
        """Measured waist, shoulder, elbow, wrist_angle (rad) and finger position (m)."""
        return self.data.qpos[self.index.arm_qpos].astype(np.float32)

    def tool_pos(self) -> np.ndarray:
        """World position of the tool point (the `tool` site)."""
        return self.data.site_xpos[self.index.tool_site].copy()

    def pos(self, name: str) -> np.ndarray:
        """World position of an object's body origin (or of a site if `name` is one)."""
        if name in self.index.body:
            return self.data.xpos[self.index.body[name]].copy()
        return self.data.site(name).xpos.copy()

    def yaw(self, name: str) -> float:
        """Heading (rad) of object `name` about the world's vertical."""
        w, x, y, z = self.data.xquat[self.index.body[name]]
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    def tilt(self, name: str) -> float:
        """Angle (rad) between the object's z axis and the world's vertical."""
        zz = self.data.xmat[self.index.body[name]][8]
        return math.acos(max(-1.0, min(1.0, zz)))

    def at_rest(self, name: str) -> bool:
        """Whether object `name` moves slower than REST_LINEAR_SPEED and REST_ANGULAR_SPEED."""
        a = self.index.free_qvel[name]
        v = self.data.qvel[a:a + 6]
        return bool(np.linalg.norm(v[:3]) < REST_LINEAR_SPEED and np.linalg.norm(v[3:]) < REST_ANGULAR_SPEED)

    def finger_contacts(self, name: str) -> tuple[bool, bool]:
        """Whether the left and the right finger pad touch object `name`."""
        geoms = self._object_geoms[name]
        left_pad, right_pad = self.index.finger_pads
        left = right = False
        for c in self.data.contact[: self.data.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            if g1 in geoms or g2 in geoms:
                other = g2 if g1 in geoms else g1
                left |= other == left_pad
                right |= other == right_pad
        return left, right

    def robot_touches(self, name: str) -> bool:
        """Whether any robot geom (fingers, gripper, wrist, links, base) touches object `name`."""
        geoms, robot = self._object_geoms[name], self._robot_geoms
        for c in self.data.contact[: self.data.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            if (g1 in geoms and g2 in robot) or (g2 in geoms and g1 in robot):
                return True
        return False

    def touching(self, name: str, other: str) -> bool:
        """Whether objects `name` and `other` are in contact."""
        a, b = self._object_geoms[name], self._object_geoms[other]
        for c in self.data.contact[: self.data.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            if (g1 in a and g2 in b) or (g1 in b and g2 in a):
                return True
        return False
