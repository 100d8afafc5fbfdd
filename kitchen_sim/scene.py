"""Compile the kitchen scene and resolve every name the simulator code uses into ids, once."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from kitchen_sim import constants as C


def load_model(path: Path = C.SCENE_XML) -> mujoco.MjModel:
    """The compiled scene (robot + kitchen + cameras).

    Raises:
        FileNotFoundError: the scene file `path` is missing.
    """
    if not Path(path).exists():
        raise FileNotFoundError(f"scene file {path} is missing; reinstall the package (pip install -e .)")
    return mujoco.MjModel.from_xml_path(str(path))


OBJECTS = ("pot", "lid_a", "pan", "plate", "lid_b", "ball")  # the free bodies: the props the tasks move


@dataclass(frozen=True)
class SceneIndex:
    """Ids and qpos/qvel addresses looked up by name from the MJCF (no bare slices elsewhere)."""

    action_actuators: np.ndarray  # actuator ids in ACTION_NAMES order
    fixed_actuators: dict[str, int]
    arm_qpos: np.ndarray  # qpos addresses of waist, shoulder, elbow, wrist_angle, left_finger
    tool_site: int
    finger_pads: tuple[int, int]
    body: dict[str, int]
    free_qpos: dict[str, int]  # object name -> qpos address of its free joint
    free_qvel: dict[str, int]
    occluder_mocap: int
    home_key: int

    @classmethod
    def build(cls, model: mujoco.MjModel) -> SceneIndex:
        """Look every name the simulator code uses up in `model`."""
        act = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n)  # noqa: E731
        joint = lambda n: model.joint(n)  # noqa: E731
        objects = OBJECTS
        return cls(
            action_actuators=np.array([act(n) for n in C.ACTION_ACTUATORS]),
            fixed_actuators={n: act(n) for n in C.FIXED_JOINTS},
            arm_qpos=np.array([joint(n).qposadr[0] for n in
                               ("waist", "shoulder", "elbow", "wrist_angle", "left_finger")]),
            tool_site=model.site(C.TOOL_SITE).id,
            finger_pads=tuple(model.geom(n).id for n in C.FINGER_PADS),
            body={n: model.body(n).id for n in objects},
            free_qpos={n: joint(f"{n}_free").qposadr[0] for n in objects},
            free_qvel={n: joint(f"{n}_free").dofadr[0] for n in objects},
            occluder_mocap=model.body("occluder").mocapid[0],
            home_key=model.key("home").id,
        )
