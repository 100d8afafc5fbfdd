"""Render the three cameras of a simulator state under a `VisualPerturbation` (model edits only).

The renderer keeps its own model (`visual_model()`: the scene plus hidden distractor slots) and
its own data: a perturbation edits that model's camera poses, lights, colours and distractor
slots, and a state is copied in (with the perturbation's prop offsets added to the copy), so the
physics that produced the state is never touched.

A state recorded after `mj_step` (an episode file's `/sim/qpos`, or a live env's data) has
positions one integration step ahead of the kinematics its image was rendered from (`mj_step`
computes kinematics, then integrates); `render` steps the positions back by one timestep with
the recorded velocities first, so that with nothing perturbed it reproduces those images exactly.
"""

from __future__ import annotations

import mujoco
import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.image_scale import camera_shapes
from kitchen_sim.physics import OCCLUDER_HIDDEN
from kitchen_sim.render import CameraRenderer
from kitchen_sim.scene import OBJECTS, SceneIndex
from kitchen_sim.visual.distractors import MAX_DISTRACTORS, slot_name, visual_model
from kitchen_sim.visual.perturbation import COLOUR_GROUPS, VisualPerturbation

GEOM_TYPES = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
              "sphere": mujoco.mjtGeom.mjGEOM_SPHERE}
EDITED = ("cam_pos", "cam_quat", "light_dir", "light_diffuse", "light_ambient", "light_specular",
          "geom_rgba", "mat_rgba", "geom_pos", "geom_quat", "geom_size", "geom_type")


def _quat(rotvec) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q, np.asarray(rotvec, float) / max(np.linalg.norm(rotvec), 1e-300),
                              float(np.linalg.norm(rotvec)))
    return q


def _rotate(rotvec, v) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, float), _quat(rotvec))
    return out


class ViewRenderer:
    """The camera images of simulator states, under one perturbation at a time.

    Args:
        supersample: as `kitchen_sim.render.CameraRenderer` (the env's images use 1).
        image_scale: the images' size in units of the benchmark's (`kitchen_sim.image_scale`).
    """

    def __init__(self, supersample: int = 1, image_scale: float = 1.0):
        self.camera_shapes = camera_shapes(image_scale)
        m = self.model = visual_model()
        self.data = mujoco.MjData(m)
        self._renderer = CameraRenderer(m, supersample)
        self._nominal = {name: getattr(m, name).copy() for name in EDITED}
        self._headlight = (m.vis.headlight.ambient.copy(), m.vis.headlight.diffuse.copy())
        self._slots = [m.geom(slot_name(i)).id for i in range(MAX_DISTRACTORS)]
        self._cameras = {cam: m.camera(cam).id for cam in C.CAMERAS}
        self._ceiling = m.light("ceiling").id
        self._groups = {g: self._group(g, what) for g, what in COLOUR_GROUPS.items()}
        self._free = SceneIndex.build(m).free_qpos  # free body -> qpos address: where props_cm offsets go
        self.perturbation = VisualPerturbation()

    def _group(self, name: str, what) -> tuple[str, list[int]]:
        """("mat", [material id]) or ("geom", [geom ids whose names start with one of `what`])."""
        m = self.model
        if isinstance(what, str):
            return "mat", [m.material(what.removeprefix("material:")).id]
        ids = [i for i in range(m.ngeom) if m.geom(i).name.startswith(what)]
        if not ids:
            raise ValueError(f"colour group {name!r}: no geom named {' or '.join(what)}* in the scene")
        return "geom", ids

    def apply(self, perturbation: VisualPerturbation) -> None:
        """Render from now on under `perturbation` (replacing the previous one entirely)."""
        m = self.model
        for name, value in self._nominal.items():
            getattr(m, name)[:] = value
        m.vis.headlight.ambient[:], m.vis.headlight.diffuse[:] = self._headlight
        for cam, offset in perturbation.cameras.items():
            i = self._cameras[cam]
            m.cam_pos[i] += offset.shift
            mujoco.mju_mulQuat(m.cam_quat[i], self._nominal["cam_quat"][i], _quat(offset.rotation))
        light = perturbation.light
        gain = light.scale * np.asarray(light.tint)
        m.light_diffuse[:] *= gain
        m.light_ambient[:] *= gain
        m.light_specular[:] *= gain
        m.vis.headlight.ambient[:] *= gain
        m.vis.headlight.diffuse[:] *= gain
        m.light_dir[self._ceiling] = _rotate(light.tilt, self._nominal["light_dir"][self._ceiling])
        for group, shift in perturbation.colours.items():
            kind, ids = self._groups[group]
            table = m.mat_rgba if kind == "mat" else m.geom_rgba
            table[ids, :3] = np.clip(table[ids, :3] + np.asarray(shift), 0.0, 1.0)
        if len(perturbation.distractors) > MAX_DISTRACTORS:
            raise ValueError(f"at most {MAX_DISTRACTORS} distractors, got {len(perturbation.distractors)}")
        for slot, d in zip(self._slots, perturbation.distractors, strict=False):
            m.geom_type[slot] = GEOM_TYPES[d.shape]
            m.geom_size[slot] = d.size
            m.geom_pos[slot] = (*d.pos, d.height)
            m.geom_quat[slot] = _quat((0.0, 0.0, d.yaw))
            m.geom_rgba[slot] = (*d.rgb, 1.0)
        unknown = sorted(set(perturbation.props) - set(self._free))
        if unknown:
            raise ValueError(f"props to move must be free bodies ({', '.join(OBJECTS)}), got {', '.join(unknown)}")
        self.perturbation = perturbation

    def render(self, qpos: np.ndarray, qvel: np.ndarray, mocap_pos: np.ndarray | None = None,
               mocap_quat: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The three camera images (uint8 HWC, camera order) of the state recorded as `qpos`, `qvel`.

        Args:
            mocap_pos, mocap_quat: the mocap bodies' poses (the occluder); None hides the occluder.
        """
        m, d = self.model, self.data
        d.qpos[:] = qpos
        mujoco.mj_integratePos(m, d.qpos, np.asarray(qvel, float), -m.opt.timestep)
        for body, (dx, dy) in self.perturbation.props.items():  # drawn elsewhere, the physics untouched
            d.qpos[self._free[body]:self._free[body] + 2] += (dx, dy)
        if mocap_pos is None:
            d.mocap_pos[:] = OCCLUDER_HIDDEN
            d.mocap_quat[:] = (1.0, 0.0, 0.0, 0.0)
        else:
            d.mocap_pos[:], d.mocap_quat[:] = mocap_pos, mocap_quat
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_camlight(m, d)
        return {cam: self._renderer.render(d, cam, *self.camera_shapes[cam]) for cam in C.CAMERAS}

    def close(self) -> None:
        self._renderer.close()

