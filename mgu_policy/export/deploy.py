"""deploy.json: what the real robot needs to run an export (robot, joints, limits, units,
gripper mapping, cameras, tasks, model), and the robot facts it is built from.

The facts are copied from ``kitchen_sim.constants`` and ``widowx250s.md`` §1 (this package never
imports the simulator); ``test_export.py`` checks that the two copies agree.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from mgu_policy import checkpoint
from mgu_policy.export.graphs import io_spec
from mgu_policy.registry import model_kind

FORMAT = "mgu-kitchen-export"
FORMAT_VERSION = 1
ONNX_FILE = "policy.onnx"
DEPLOY_FILE = "deploy.json"
CHECKSUM_FILE = "checksums.sha256"
EXPORT_FILES = (ONNX_FILE, checkpoint.WEIGHTS_FILE, checkpoint.CONFIG_FILE, DEPLOY_FILE)
OPSET = 17
PARITY_TOL = 1e-4
FORBIDDEN_OPS = frozenset({"GRU", "LSTM", "RNN", "Loop", "Scan", "If"})

# ---------------------------------------------------------------- robot facts (copied)
ROBOT_MODEL = "wx250s"
# Interbotix "arm" group order (widowx250s.md §1.2, field-notes §5).
ARM_JOINTS = ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate")
JOINT_LIMITS = {  # rad, URDF = firmware defaults
    "waist": (-3.14158, 3.14158),
    "shoulder": (-1.88496, 1.98968),
    "elbow": (-2.14675, 1.60570),
    "forearm_roll": (-3.14158, 3.14158),
    "wrist_angle": (-1.74533, 2.14675),
    "wrist_rotate": (-3.14158, 3.14158),
}
ACTION_NAMES = ("waist", "shoulder", "elbow", "wrist_angle", "gripper")
FIXED_JOINTS = {"forearm_roll": 0.0, "wrist_rotate": 0.0}
GRIPPER_CLOSED = 0.015  # left finger joint position (m); pad gap = 2 q - 0.018
GRIPPER_OPEN = 0.037
CONTROL_PERIOD = 0.1  # s
EPISODE_STEPS = 60
CAMERA_FOVY = 42.5  # deg, D435 colour stream, every resolution
CAPTURE_SHAPE = (480, 640)  # (H, W) of the D435 colour stream the paper recorded

# The real gripper runs in PWM mode (Interbotix modes.yaml): it can close (grasp) or open
# (release) at a pressure, not go to a position. The sim command, the left finger position,
# is the same quantity as the real left_finger joint state, so it maps to a binary command by
# threshold, with hysteresis so that a command hovering at the midpoint does not chatter.
GRIPPER_MID = 0.5 * (GRIPPER_CLOSED + GRIPPER_OPEN)  # 0.026 m, 34 mm pad gap
GRIPPER_HYSTERESIS = 0.002  # m each side of the midpoint
GRIPPER_PRESSURE = 0.5  # Interbotix set_pressure fraction (BridgeData's value)

# Real-arm motion profile per command (Interbotix set_joint_positions, blocking=False).
MOVING_TIME = 2 * CONTROL_PERIOD  # s: a smooth profile that a new command interrupts
ACCEL_TIME = CONTROL_PERIOD  # s: moving_time / 2, a triangular velocity profile


def _variant_name(config: Any) -> str | None:
    """The most specific variant `config` matches (`proposed_literal` before `proposed`), or None."""
    from mgu_policy.variants import VARIANTS

    matching = [(len(v.delta), name) for name, v in VARIANTS.items()
                if v.model == config.model and all(getattr(config, k) == x for k, x in v.delta.items())]
    return max(matching)[1] if matching else None


def _camera_entry(cam: str, shape: tuple[int, int]) -> dict[str, Any]:
    h, w = shape
    cap_h, cap_w = CAPTURE_SHAPE
    entry: dict[str, Any] = {
        "name": cam,
        "height": h,
        "width": w,
        "fovy_deg": CAMERA_FOVY,
        "device": "Intel RealSense D435, colour stream",
        "capture": {"height": cap_h, "width": cap_w},
        "resize": "area",
    }
    if cam == "top":
        side = min(cap_h, cap_w)
        entry["crop"] = {
            "y0": (cap_h - side) // 2, "x0": (cap_w - side) // 2, "height": side, "width": side,
            "note": "square crop of the task area, then resize (the paper: 480x480 -> 48x48). "
                    "The centred 480x480 crop of a 640x480 D435 frame has a 42.5 deg field of "
                    "view both ways, exactly the simulated top camera's: mount the camera "
                    "above the task area's centre rather than moving the crop box.",
        }
    else:
        entry["crop"] = None
        entry["note"] = ("no crop: the whole 640x480 frame resized (the paper: 480x640 -> "
                         "48x64); same 4:3 aspect and 42.5 deg vertical field of view as the sim")
    return entry


def deploy_manifest(policy: nn.Module, ops: list[str]) -> dict[str, Any]:
    """Everything the runtime and the robot adapter need, as a JSON-ready dict."""
    # Long on purpose: one literal that reads top to bottom as deploy.json does.
    import onnx

    config = policy.config
    if config.action_dim != len(ACTION_NAMES):
        raise ValueError(f"the wx250s deployment expects action_dim {len(ACTION_NAMES)} "
                         f"({', '.join(ACTION_NAMES)}), the checkpoint has {config.action_dim}")
    inputs, outputs = io_spec(config)
    low = [*(JOINT_LIMITS[j][0] for j in ACTION_NAMES[:4]), GRIPPER_CLOSED]
    high = [*(JOINT_LIMITS[j][1] for j in ACTION_NAMES[:4]), GRIPPER_OPEN]
    model: dict[str, Any] = {
        "kind": config.model,
        "variant": _variant_name(config),
        "num_views": len(config.camera_names),
    }
    if model_kind(config.model).recurrent:
        model.update(state_size=config.gru_hidden, latent_dim=config.latent_dim,
                     fusion=config.fusion, missing_view=config.missing_view,
                     chunk_size=None, temporal_ensemble=None, ensemble_decay=None)
    else:
        model.update(state_size=0, chunk_size=config.chunk_size,
                     temporal_ensemble=bool(config.temporal_ensemble),
                     ensemble_decay=float(config.ensemble_decay), missing_view="blank")
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "model": model,
        "onnx": {
            "file": ONNX_FILE,
            "opset": OPSET,
            "exporter": "torch.onnx.export(dynamo=False), TorchScript-based; GRU as matmuls",
            "ops": ops,
            "inputs": inputs,
            "outputs": outputs,
            "parity_tolerance": PARITY_TOL,
        },
        "robot": {
            "model": ROBOT_MODEL,
            "group_name": "arm",
            "gripper_name": "gripper",
            "joint_names": list(ARM_JOINTS),
            "policy_joints": list(ACTION_NAMES[:4]),
            "fixed_joints": dict(FIXED_JOINTS),
            "joint_limits": {j: list(JOINT_LIMITS[j]) for j in ARM_JOINTS},
            "units": {"joints": "rad", "gripper": "m"},
        },
        "action": {
            "names": list(ACTION_NAMES),
            "units": ["rad", "rad", "rad", "rad", "m"],
            "meaning": "absolute targets: waist, shoulder, elbow, wrist_angle (rad) and the "
                       "left finger joint position (m)",
            "low": low,
            "high": high,
            "clip": "the runtime clips every command to [low, high]",
            "normaliser": {"mean": policy.action_mean.tolist(),
                           "std": policy.action_std.tolist(),
                           "note": "applied inside the graph; listed for telemetry only"},
        },
        "control": {
            "period_s": CONTROL_PERIOD,
            "episode_steps": EPISODE_STEPS,
            "moving_time_s": MOVING_TIME,
            "accel_time_s": ACCEL_TIME,
            "blocking": False,
        },
        "gripper": {
            "sim_command": "left finger joint position (m): 0.015 closed ... 0.037 open; "
                           "pad gap = 2 q - 0.018 (12 ... 56 mm)",
            "closed_m": GRIPPER_CLOSED,
            "open_m": GRIPPER_OPEN,
            "real_mode": "pwm",
            "close_below_m": GRIPPER_MID - GRIPPER_HYSTERESIS,
            "open_above_m": GRIPPER_MID + GRIPPER_HYSTERESIS,
            "pressure": GRIPPER_PRESSURE,
            "mapping": "the Interbotix gripper runs in PWM mode (open/close at a pressure, "
                       "stopping at the finger limits or on the object), so the command is "
                       "thresholded: below close_below_m -> gripper.grasp(delay=0), above "
                       "open_above_m -> gripper.release(delay=0), in between -> keep the last "
                       "state; sent only on a change. The sim command is the same quantity "
                       "as the real left_finger joint state (URDF 0.015-0.037 m), so a "
                       "position-mode gripper could take it unchanged.",
        },
        "cameras": [_camera_entry(cam, config.image_shapes[cam]) for cam in config.camera_names],
        "tasks": list(config.task_names),
        "versions": {"torch": torch.__version__, "onnx": onnx.__version__},
    }
