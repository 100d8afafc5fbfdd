"""Sim-to-real export: one self-describing folder that a torch-free runtime (and the arm) runs.

:func:`export` turns a checkpoint folder (``config.json`` + ``model.safetensors``) into::

    EXPORT/
      policy.onnx         one control step (MGU family) or one chunk prediction (ACT)
      model.safetensors   the checkpoint's weights, copied (rebuild in torch with checkpoint.load)
      config.json         the checkpoint's config, copied
      deploy.json         robot, joints, limits, units, gripper mapping, cameras, tasks, model
      checksums.sha256    sha256 of the four files above (``sha256sum -c`` format)

The folder is written under a temporary name beside ``out_dir`` and renamed into place, so a
crash never leaves a half-written export under the final name.

The ONNX graph, batch-free (one robot, one step):

- MGU family: inputs ``{camera}`` uint8 ``(H, W, 3)`` for each camera, ``task`` float32
  ``(num_tasks,)`` one-hot, ``h`` float32 ``(gru_hidden,)`` (zeros at an episode's start), and
  ``present`` bool ``(V,)`` only when ``missing_view == "renormalise"``; outputs ``command``
  float32 ``(5,)`` in physical units, ``h_next`` ``(gru_hidden,)`` and ``gate_weights``
  ``(V, latent_dim)``. The uint8 -> [0, 1] conversion, the encoders' centring and the action
  de-normalisation are inside the graph.
- ACT: inputs the images and ``task``; output ``chunk`` float32 ``(chunk_size, 5)``,
  de-normalised. Temporal ensembling is not in the graph: :mod:`mgu_policy.runtime`
  reimplements :class:`mgu_policy.act.ensemble.TemporalEnsembler` in numpy.

Exporter choice: the TorchScript-based exporter, ``torch.onnx.export(..., dynamo=False)``, at
opset 17, and the GRU cell written out as plain matrix products (:class:`mgu_policy.onnx_graphs.MatmulGRUCell`), so
the graph holds no ONNX ``GRU`` node at all. Why:

- ``dynamo=True`` (the default since torch 2.9) has emitted ``GRU`` nodes with the wrong
  ``linear_before_reset`` (pytorch#189225): the graph runs and is silently wrong. PyTorch's
  GRU applies the reset gate after the hidden-side linear map (ONNX ``linear_before_reset=1``);
  with plain matmuls there is no attribute to get wrong, whatever exporter runs.
- The dynamo exporter also needs ``onnxscript``, which this project does not depend on; the
  TorchScript exporter needs only torch (it warns that it is deprecated; the warning is
  silenced here, the choice is deliberate).
- Every export is checked before it is renamed into place: no recurrent or control-flow node
  (``GRU``, ``LSTM``, ``RNN``, ``Loop``, ``Scan``, ``If``) may appear, ``onnx.checker`` must
  pass, and onnxruntime must match the torch policy (``act()`` for the MGU family over a
  rollout with the state fed back; the de-normalised chunk for ACT) within ``PARITY_TOL``.

The few robot facts the export needs are copied below from ``kitchen_sim.constants`` and
``widowx250s.md`` §1 (this package never imports the simulator); ``test_export.py`` checks
that the two copies agree.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from mgu_policy import checkpoint
from mgu_policy.onnx_graphs import ACTChunkGraph, MGUStepGraph
from mgu_policy.runtime import file_sha256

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


def _io_spec(config: Any) -> tuple[list[dict], list[dict]]:
    """Names, dtypes and shapes of the graph's inputs and outputs."""
    inputs = [{"name": cam, "dtype": "uint8", "shape": [*config.image_shapes[cam], 3]}
              for cam in config.camera_names]
    inputs.append({"name": "task", "dtype": "float32", "shape": [config.num_tasks]})
    if config.model == "mgu":
        inputs.append({"name": "h", "dtype": "float32", "shape": [config.gru_hidden]})
        if config.missing_view == "renormalise":
            inputs.append({"name": "present", "dtype": "bool",
                           "shape": [len(config.camera_names)]})
        outputs = [
            {"name": "command", "dtype": "float32", "shape": [config.action_dim]},
            {"name": "h_next", "dtype": "float32", "shape": [config.gru_hidden]},
            {"name": "gate_weights", "dtype": "float32",
             "shape": [len(config.camera_names), config.latent_dim]},
        ]
    else:
        outputs = [{"name": "chunk", "dtype": "float32",
                    "shape": [config.chunk_size, config.action_dim]}]
    return inputs, outputs


def _example_inputs(inputs: list[dict], rng: np.random.Generator) -> dict[str, np.ndarray]:
    feeds = {}
    for spec in inputs:
        shape = tuple(spec["shape"])
        if spec["dtype"] == "uint8":
            feeds[spec["name"]] = rng.integers(0, 256, size=shape, dtype=np.uint8)
        elif spec["dtype"] == "bool":
            feeds[spec["name"]] = np.ones(shape, dtype=bool)
        elif spec["name"] == "task":
            feeds[spec["name"]] = np.eye(shape[0], dtype=np.float32)[rng.integers(shape[0])]
        else:
            feeds[spec["name"]] = np.zeros(shape, dtype=np.float32)
    return feeds


def _write_onnx(graph: nn.Module, config: Any, path: Path) -> None:
    inputs, outputs = _io_spec(config)
    example = _example_inputs(inputs, np.random.default_rng(0))
    args = tuple(torch.from_numpy(example[spec["name"]]) for spec in inputs)
    with warnings.catch_warnings():
        # The TorchScript exporter is chosen on purpose (module docstring): silence its
        # deprecation notice, and the tracer's notes that shapes become constants (every
        # shape is fixed here, batch-free; the parity check after the export proves it).
        warnings.simplefilter("ignore")
        torch.onnx.export(
            graph, args, str(path), dynamo=False, opset_version=OPSET,
            input_names=[s["name"] for s in inputs], output_names=[s["name"] for s in outputs],
            do_constant_folding=True,
        )


def _check_graph(path: Path) -> list[str]:
    """``onnx.checker`` and the no-recurrent-node rule; returns the graph's op types."""
    import onnx

    model = onnx.load(str(path))
    onnx.checker.check_model(model)
    ops = sorted({node.op_type for node in model.graph.node})
    bad = sorted(set(ops) & FORBIDDEN_OPS)
    if bad:
        raise RuntimeError(f"{path.name} holds {bad} nodes; the export must write the GRU as "
                           "plain matmuls (MatmulGRUCell) with the TorchScript exporter")
    return ops


def _session(path: Path):
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    options.log_severity_level = 3
    return ort.InferenceSession(str(path), sess_options=options,
                                providers=["CPUExecutionProvider"])


def verify_parity(policy: nn.Module, onnx_path: Path, steps: int = 10,
                  seed: int = 0) -> float:
    """Largest |onnxruntime - torch| over a short rollout on random frames.

    MGU family: ``steps`` steps of ``policy.act`` against the graph with ``h_next`` fed back
    (commands and gate weights). ACT: ``steps`` chunks of ``predict_chunk``, de-normalised.
    """
    config = policy.config
    policy.eval()
    inputs, _ = _io_spec(config)
    session = _session(onnx_path)
    rng = np.random.default_rng(seed)
    worst = 0.0
    policy.reset()
    hidden = np.zeros(getattr(config, "gru_hidden", 0), np.float32)
    for _ in range(steps):
        feeds = _example_inputs(inputs, rng)
        images = {cam: feeds[cam] for cam in config.camera_names}
        task = int(feeds["task"].argmax())
        if config.model == "mgu":
            feeds["h"] = hidden
            command, hidden, gates = session.run(None, feeds)
            expected = policy.act(images, task)
            expected_gates = policy.telemetry()["gate_weights"]
            worst = max(worst, float(np.abs(command - expected).max()),
                        float(np.abs(gates - expected_gates).max()))
        else:
            (chunk,) = session.run(None, feeds)
            with torch.no_grad():
                obs = {cam: torch.from_numpy(img)[None] for cam, img in images.items()}
                ref = policy.predict_chunk(obs, torch.tensor([task]))[0]
                ref = (ref * policy.action_std + policy.action_mean).numpy()
            worst = max(worst, float(np.abs(chunk - ref).max()))
    policy.reset()
    return worst


# ---------------------------------------------------------------- deploy.json
def _variant_name(config: Any) -> str | None:
    from mgu_policy.variants import VARIANTS

    for name, variant in VARIANTS.items():
        if variant.model == config.model and all(
                getattr(config, k) == v for k, v in variant.delta.items()):
            return name
    return None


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
    import onnx

    config = policy.config
    if config.action_dim != len(ACTION_NAMES):
        raise ValueError(f"the wx250s deployment expects action_dim {len(ACTION_NAMES)} "
                         f"({', '.join(ACTION_NAMES)}), the checkpoint has {config.action_dim}")
    inputs, outputs = _io_spec(config)
    low = [*(JOINT_LIMITS[j][0] for j in ACTION_NAMES[:4]), GRIPPER_CLOSED]
    high = [*(JOINT_LIMITS[j][1] for j in ACTION_NAMES[:4]), GRIPPER_OPEN]
    model: dict[str, Any] = {
        "kind": config.model,
        "variant": _variant_name(config),
        "num_views": len(config.camera_names),
    }
    if config.model == "mgu":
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


# ---------------------------------------------------------------- the export
def _check_finite_weights(policy: nn.Module) -> None:
    bad = [k for k, v in policy.state_dict().items()
           if v.is_floating_point() and not bool(torch.isfinite(v).all())]
    if bad:
        raise ValueError(f"the checkpoint holds non-finite values in {bad[:5]}; it cannot be "
                         "deployed: export a checkpoint from before the training diverged")


def _is_replaceable(out_dir: Path) -> bool:
    """An empty folder or an earlier export may be replaced; anything else is left alone."""
    names = {p.name for p in out_dir.iterdir()}
    return not names or {DEPLOY_FILE, CHECKSUM_FILE} <= names


def export(checkpoint_dir: str | os.PathLike, out_dir: str | os.PathLike,
           verify_steps: int = 10) -> Path:
    """Export a checkpoint for the torch-free runtime and the real arm.

    Args:
        checkpoint_dir: a folder with ``config.json`` + ``model.safetensors``.
        out_dir: the export folder to write; an empty folder or an earlier export there is
            replaced, any other existing folder is refused.
        verify_steps: steps of the onnxruntime-vs-torch parity check run before the rename.

    Returns:
        ``out_dir``.

    Raises:
        FileExistsError: ``out_dir`` exists and is neither empty nor an export.
        ValueError: the checkpoint is missing, corrupt, non-finite or not a 5-action policy.
        RuntimeError: the ONNX graph failed its checks (recurrent nodes, parity).
    """
    out_dir = Path(out_dir)
    checkpoint_dir = Path(checkpoint_dir)
    if out_dir.exists() and not (out_dir.is_dir() and _is_replaceable(out_dir)):
        raise FileExistsError(f"{out_dir} exists and is not an earlier export; choose a new "
                              "--out folder (an empty one or an old export is replaced)")
    policy = checkpoint.load(checkpoint_dir)
    _check_finite_weights(policy)
    config = policy.config
    reserved = {"task", "h", "present"} & set(config.camera_names)
    if reserved:
        raise ValueError(f"camera names {sorted(reserved)} clash with graph input names")

    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}.tmp-"))
    try:
        graph = MGUStepGraph(policy) if config.model == "mgu" else ACTChunkGraph(policy)
        # The exporter restores the module's train/eval flag afterwards (recursively): the
        # wrapper must itself be in eval mode, or ACT's dropout comes back on.
        _write_onnx(graph.eval(), config, tmp / ONNX_FILE)
        policy.eval()
        ops = _check_graph(tmp / ONNX_FILE)
        worst = verify_parity(policy, tmp / ONNX_FILE, steps=verify_steps)
        if not worst <= PARITY_TOL:
            raise RuntimeError(f"onnxruntime differs from torch by {worst:.3g} "
                               f"(> {PARITY_TOL}); the export is wrong, not written")
        for name in (checkpoint.WEIGHTS_FILE, checkpoint.CONFIG_FILE):
            shutil.copyfile(checkpoint_dir / name, tmp / name)
        manifest = deploy_manifest(policy, ops)
        manifest["onnx"]["parity_max_abs"] = worst
        (tmp / DEPLOY_FILE).write_text(json.dumps(manifest, indent=2) + "\n")
        lines = [f"{file_sha256(tmp / name)}  {name}\n" for name in sorted(EXPORT_FILES)]
        (tmp / CHECKSUM_FILE).write_text("".join(lines))
        os.chmod(tmp, 0o755)
        if out_dir.exists():
            # rename(2) may replace an empty folder: the old export moves aside in one step
            old = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}.old-"))
            os.replace(out_dir, old)
            os.replace(tmp, out_dir)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out_dir)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return out_dir
