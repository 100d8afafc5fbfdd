"""Fit the ONNX example policy: ridge regression from pooled camera images and the task to the action.

    python examples/fit_onnx_policy.py --data data/kitchen --out runs/onnx_linear.onnx [--ridge 1.0]

Each image is averaged down to GRID x GRID cells per channel; those cells of the three cameras
and the task one-hot, standardised, map linearly to the standardised action at the same step.
The weights come from numpy in closed form on the training split of a `mgu demos` dataset; the
graph is written with onnx's helper API (no torch, nothing downloaded) and kept only if
onnxruntime reproduces numpy's predictions on the first training episode.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import h5py
import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper
from onnx_policy import CAMERAS, INPUTS, OUTPUT, model_inputs

GRID = 4  # cells per image side
OPSET = 17
STD_FLOOR = 1e-6  # a constant feature or action keeps a unit scale
TOLERANCE = 1e-3  # rad (m for the gripper): float32 in onnxruntime against float64 in numpy


def features(feeds: dict[str, np.ndarray]) -> np.ndarray:
    """(N, 3 * GRID * GRID * 3 + 5): what the graph computes before its linear map, in numpy."""
    pooled = []
    for c in CAMERAS:
        x = feeds[f"observation.images.{c}"]
        n, ch, h, w = x.shape
        pooled.append(x.reshape(n, ch, GRID, h // GRID, GRID, w // GRID).mean(axis=(3, 5)).reshape(n, -1))
    return np.concatenate([*pooled, feeds["observation.task"]], axis=1)


def training_batches(data: Path):
    """(feeds, actions) of every training episode of the dataset at `data`."""
    manifest = json.loads((data / "manifest.json").read_text())
    eye = np.eye(len(manifest["task_names"]), dtype=np.float32)
    for episode in manifest["episodes"]:
        if episode["split"] != "train":
            continue
        with h5py.File(data / episode["file"], "r") as f:
            pixels = {c: f[f"observations/images/{c}"][:] for c in CAMERAS}
            actions = f["action"][:].astype(np.float64)
        onehot = np.repeat(eye[manifest["task_names"].index(episode["task"])][None], len(actions), axis=0)
        yield model_inputs(pixels, onehot), actions


def fit(data: Path, out: Path, ridge: float = 1.0) -> Path:
    """Fit the policy on `data`'s training split and write it to `out` (checked by onnxruntime)."""
    batches = list(training_batches(Path(data)))
    if not batches:
        raise ValueError(f"{data} has no training episodes; make a dataset with `mgu demos --out {data}`")
    x = np.concatenate([features(f) for f, _ in batches]).astype(np.float64)
    y = np.concatenate([a for _, a in batches])
    x_mean, x_std = x.mean(0), np.maximum(x.std(0), STD_FLOOR)
    y_mean, y_std = y.mean(0), np.maximum(y.std(0), STD_FLOOR)
    z = (x - x_mean) / x_std
    weights = np.linalg.solve(z.T @ z + ridge * np.eye(z.shape[1]), z.T @ ((y - y_mean) / y_std))
    first = batches[0][0]
    model = graph(first, x_mean, x_std, weights, y_mean, y_std)
    expected = ((features(first) - x_mean) / x_std) @ weights * y_std + y_mean
    session = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    (got,) = session.run([OUTPUT], first)
    if not np.allclose(got, expected, rtol=0, atol=TOLERANCE):
        raise RuntimeError(f"onnxruntime differs from numpy by {np.abs(got - expected).max():.2e}; not written")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    onnx.save(model, out)
    return out


def graph(example: dict[str, np.ndarray], x_mean, x_std, weights, y_mean, y_std) -> onnx.ModelProto:
    """The ONNX model: AveragePool per camera, Flatten, Concat with the task, standardise, Gemm, de-standardise."""
    f32 = {name: numpy_helper.from_array(np.asarray(v, dtype=np.float32), name) for name, v in
           {"x_mean": x_mean, "x_std": x_std, "weights": weights, "bias": np.zeros(len(y_mean)),
            "y_mean": y_mean, "y_std": y_std}.items()}
    nodes, flat = [], []
    for c in CAMERAS:
        h, w = example[f"observation.images.{c}"].shape[2:]
        kernel = [h // GRID, w // GRID]
        nodes += [helper.make_node("AveragePool", [f"observation.images.{c}"], [f"pool_{c}"], kernel_shape=kernel,
                                   strides=kernel),
                  helper.make_node("Flatten", [f"pool_{c}"], [f"flat_{c}"], axis=1)]
        flat.append(f"flat_{c}")
    nodes += [helper.make_node("Concat", [*flat, "observation.task"], ["features"], axis=1),
              helper.make_node("Sub", ["features", "x_mean"], ["centred"]),
              helper.make_node("Div", ["centred", "x_std"], ["z"]),
              helper.make_node("Gemm", ["z", "weights", "bias"], ["action_z"]),
              helper.make_node("Mul", ["action_z", "y_std"], ["scaled"]),
              helper.make_node("Add", ["scaled", "y_mean"], [OUTPUT])]
    inputs = [helper.make_tensor_value_info(name, TensorProto.FLOAT, ["N", *example[name].shape[1:]]) for name in INPUTS]
    output = helper.make_tensor_value_info(OUTPUT, TensorProto.FLOAT, ["N", len(y_mean)])
    body = helper.make_graph(nodes, "ridge_policy", inputs, [output], initializer=list(f32.values()))
    model = helper.make_model(body, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="fit_onnx_policy")
    onnx.checker.check_model(model)
    return model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True, help="a dataset folder written by `mgu demos`")
    parser.add_argument("--out", type=Path, required=True, help="the .onnx file to write")
    parser.add_argument("--ridge", type=float, default=1.0, help="ridge penalty on the standardised weights")
    args = parser.parse_args()
    print(f"wrote {fit(args.data, args.out, args.ridge)}")


if __name__ == "__main__":
    main()
