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
  de-normalised. Temporal ensembling is not in the graph: :mod:`mgu_policy.robot.runtime` runs
  :class:`mgu_policy.robot.ensemble.TemporalEnsembler` (numpy), the class ``ACTPolicy`` uses.

Exporter choice: the TorchScript-based exporter, ``torch.onnx.export(..., dynamo=False)``, at
opset 17, and the GRU cell written out as plain matrix products (:class:`mgu_policy.export.graphs.MatmulGRUCell`), so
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

The graphs live in :mod:`mgu_policy.export.graphs`; ``deploy.json`` and the robot facts it is
built from in :mod:`mgu_policy.export.deploy`.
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
from mgu_policy.export.deploy import (
    CHECKSUM_FILE,
    DEPLOY_FILE,
    EXPORT_FILES,
    FORBIDDEN_OPS,
    ONNX_FILE,
    OPSET,
    PARITY_TOL,
    deploy_manifest,
)
from mgu_policy.export.graphs import io_spec
from mgu_policy.files import share_like_mkdir
from mgu_policy.registry import graph_class, model_kind
from mgu_policy.robot.hashing import file_sha256


def _example_inputs(inputs: list[dict], rng: np.random.Generator) -> dict[str, np.ndarray]:
    feeds = {}
    for spec in inputs:
        shape = tuple(spec["shape"])
        if spec["dtype"] == "uint8":
            feeds[spec["name"]] = rng.integers(0, 256, size=shape, dtype=np.uint8)
        elif spec["dtype"] == "bool":
            feeds[spec["name"]] = np.ones(shape, dtype=bool)
        elif spec["dtype"] == "int64":
            feeds[spec["name"]] = np.asarray(rng.integers(0, 100), dtype=np.int64).reshape(shape)
        elif spec["name"] == "task":
            feeds[spec["name"]] = np.eye(shape[0], dtype=np.float32)[rng.integers(shape[0])]
        else:
            feeds[spec["name"]] = np.zeros(shape, dtype=np.float32)
    return feeds


def _write_onnx(graph: nn.Module, config: Any, path: Path) -> None:
    inputs, outputs = io_spec(config)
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
    inputs, _ = io_spec(config)
    session = _session(onnx_path)
    rng = np.random.default_rng(seed)
    worst = 0.0
    policy.reset()
    hidden = np.zeros(getattr(config, "gru_hidden", 0), np.float32)
    for index in range(steps):
        feeds = _example_inputs(inputs, rng)
        images = {cam: feeds[cam] for cam in config.camera_names}
        task = int(feeds["task"].argmax())
        if model_kind(config.model).recurrent:
            feeds["h"] = hidden
            if "step" in feeds:  # the policy counts its own steps from reset
                feeds["step"] = np.asarray(index, dtype=np.int64)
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
           verify_steps: int = 10, protocol: int = 1) -> Path:
    """Export a checkpoint for the torch-free runtime and the real arm.

    Args:
        checkpoint_dir: a folder with ``config.json`` + ``model.safetensors``.
        out_dir: the export folder to write; an empty folder or an earlier export there is
            replaced, any other existing folder is refused.
        verify_steps: steps of the onnxruntime-vs-torch parity check run before the rename.
        protocol: the benchmark protocol whose episodes the policy was trained on, recorded in
            ``deploy.json`` when it is not 1 (the robot ignores it; `mgu eval --exported` reads it).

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
    share_like_mkdir(tmp)
    try:
        graph = graph_class(config.model)(policy)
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
        if protocol != 1:  # absent for protocol 1, whose exports stay as they were
            manifest["protocol"] = int(protocol)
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
