"""Names from the MJCF, in their fixed orders, and the numbers of the action contract."""

from __future__ import annotations

from pathlib import Path

import numpy as np

ASSETS_DIR = Path(__file__).resolve().parent.parent / "assets"
SCENE_XML = ASSETS_DIR / "kitchen_scene.xml"
ROBOT_ALONE_XML = ASSETS_DIR / "wx250s_alone.xml"

TASK_NAMES = ("lid_opening", "pan_transport", "ball_transport", "lid_closing", "lid_transport")

CAMERAS = ("top", "side", "hand")
CAMERA_SHAPES = {"top": (48, 48), "side": (48, 64), "hand": (48, 64)}  # (height, width)
CAMERA_FOVY = 42.5  # degrees, Intel RealSense D435 colour stream

ARM_JOINTS = ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate")
FINGER_JOINTS = ("left_finger", "right_finger")
ACTUATORS = ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate", "gripper")

# The policy drives these five; forearm_roll and wrist_rotate stay at FIXED_JOINTS.
ACTION_NAMES = ("waist", "shoulder", "elbow", "wrist_angle", "gripper")
ACTION_ACTUATORS = ("waist", "shoulder", "elbow", "wrist_angle", "gripper")
FIXED_JOINTS = {"forearm_roll": 0.0, "wrist_rotate": 0.0}
ACTION_LOW = np.array([-3.14158, -1.88496, -2.14675, -1.74533, 0.015], dtype=np.float32)
ACTION_HIGH = np.array([3.14158, 1.98968, 1.60570, 2.14675, 0.037], dtype=np.float32)
GRIPPER_OPEN = 0.037  # finger joint position (m); pad gap = 2 * q - 0.018
GRIPPER_CLOSED = 0.015

CONTROL_PERIOD = 0.1  # s per control step (10 Hz)
EPISODE_STEPS = 60
TARGET_RAMP = 0.5  # fraction of a control period over which the joint target ramps to the action

HOME_ACTION = np.array([0.0, -0.179, 0.3679, 1.3819, GRIPPER_OPEN], dtype=np.float32)

ROBOT_ROOT_BODY = "base_link"  # every geom of the bodies under it belongs to the robot
TOOL_SITE = "tool"
FINGER_PADS = ("left_finger_pad", "right_finger_pad")
