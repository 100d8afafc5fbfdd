"""A plug-in that runs an ONNX file made to LeRobot's conventions, with onnxruntime only (no torch).

The file takes `observation.images.<camera>`: float32 (N, 3, H, W) in [0, 1] (channels first, as
LeRobot's policies take images) and `observation.task`: float32 (N, 5), the task one-hot; it gives
`action`: float32 (N, 5) in the benchmark's units (its normalisation is inside the graph).
`examples/fit_onnx_policy.py` fits one to demonstrations:

    python examples/fit_onnx_policy.py --data data/kitchen --out runs/onnx_linear.onnx
    mgu eval --policy examples/onnx_policy.py:OnnxPolicy --policy-arg model=runs/onnx_linear.onnx --out onnx.json

Needs `onnxruntime` (`pip install -e ".[export]"`; the dev install has it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnxruntime as ort

CAMERAS = ("top", "side", "hand")
INPUTS = (*(f"observation.images.{c}" for c in CAMERAS), "observation.task")
OUTPUT = "action"


def model_inputs(pixels: dict[str, np.ndarray], task_onehot: np.ndarray) -> dict[str, np.ndarray]:
    """A batch of frames in the file's convention.

    Args:
        pixels: camera -> uint8 (N, H, W, 3).
        task_onehot: (N, 5).
    """
    feeds = {f"observation.images.{c}": np.ascontiguousarray(pixels[c].transpose(0, 3, 1, 2), dtype=np.float32) / 255.0
             for c in CAMERAS}  # (N, H, W, 3) -> (N, 3, H, W)
    feeds["observation.task"] = np.asarray(task_onehot, dtype=np.float32)
    return feeds


class OnnxPolicy:
    """One ONNX forward pass per step on the images and the task; no state between steps.

    Args:
        model: the .onnx file.
    """

    def __init__(self, model: str):
        if not Path(model).is_file():
            raise FileNotFoundError(f"no ONNX file {model}; make one with examples/fit_onnx_policy.py")
        options = ort.SessionOptions()
        options.intra_op_num_threads = 1  # a rollout worker is one core's share
        self.session = ort.InferenceSession(model, options, providers=["CPUExecutionProvider"])
        names = tuple(i.name for i in self.session.get_inputs())
        if sorted(names) != sorted(INPUTS) or [o.name for o in self.session.get_outputs()] != [OUTPUT]:
            raise ValueError(f"{model} takes {names}, not {INPUTS} -> {OUTPUT}; make it with examples/fit_onnx_policy.py")

    def reset(self, task: str) -> None:
        pass

    def act(self, observation: dict) -> np.ndarray:
        pixels = {c: observation["pixels"][c][None] for c in CAMERAS}
        (action,) = self.session.run([OUTPUT], model_inputs(pixels, observation["task_onehot"][None]))
        return action[0]
