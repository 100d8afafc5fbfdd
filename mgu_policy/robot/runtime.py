"""The torch-free policy runtime: runs an export folder with numpy and onnxruntime only.

This module imports neither torch nor anything of this package that does, so it runs on a
robot computer with nothing but ``numpy`` and ``onnxruntime`` installed::

    rt = PolicyRuntime("EXPORT")          # verifies checksums.sha256 first
    rt.reset()                            # start of an episode
    command = rt.step({"top": top, "side": side, "hand": hand}, "lid_opening")
    rt.telemetry()["gate_weights"]        # (V, D) for the multi-view gating unit (MGU) family

``step`` validates the frames (camera names, uint8, (H, W, 3) of the export), runs one control
step, refuses non-finite outputs and clips the command to the joint limits in ``deploy.json``.
How a model kind's graph is driven is its stepper (:mod:`mgu_policy.robot.steppers`, named by
:mod:`mgu_policy.registry`): the MGU family's state is fed back each step; for ACT the graph
predicts a chunk every step and :class:`mgu_policy.robot.ensemble.TemporalEnsembler` (numpy, the
same class torch's ``ACTPolicy`` uses) averages the chunks covering the step.
:func:`prepare_frame` turns a raw 640x480 camera frame into the export's input (crop, area
resize) as ``deploy.json`` describes.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mgu_policy.registry import runtime_class
from mgu_policy.robot.hashing import file_sha256

FORMAT = "mgu-kitchen-export"
FORMAT_VERSION = 1
DEPLOY_FILE = "deploy.json"
CHECKSUM_FILE = "checksums.sha256"
REQUIRED_FILES = ("policy.onnx", "deploy.json", "config.json", "model.safetensors")
_DTYPES = {"uint8": np.uint8, "float32": np.float32, "bool": np.bool_}
_ORT_TYPES = {"uint8": "tensor(uint8)", "float32": "tensor(float)", "bool": "tensor(bool)",
              "int64": "tensor(int64)"}


class ExportError(ValueError):
    """The export folder is incomplete, tampered with, or not one this runtime can run."""


class NonFiniteOutputError(RuntimeError):
    """The graph produced NaN or infinity; nothing was returned and the state was kept."""


def verify_export(export_dir: str | os.PathLike) -> dict[str, Any]:
    """Check every file against ``checksums.sha256`` and return the parsed ``deploy.json``.

    Raises:
        ExportError: the folder or a file is missing, a checksum differs (the message names
            the file), or ``deploy.json`` is not this format.
    """
    root = Path(export_dir)
    fix = "export the checkpoint again (`mgu export --run RUN --out EXPORT`)"
    if not root.is_dir():
        raise ExportError(f"no export folder at {root}; {fix}")
    listing = root / CHECKSUM_FILE
    if not listing.is_file():
        raise ExportError(f"{root} has no {CHECKSUM_FILE}: not a complete export; {fix}")
    expected: dict[str, str] = {}
    for number, line in enumerate(listing.read_text().splitlines(), 1):
        if not line.strip():
            continue
        digest, sep, name = line.partition("  ")
        name = name.lstrip("*")
        if not sep or len(digest) != 64 or not name or "/" in name or name.startswith("."):
            raise ExportError(f"{listing} line {number} is malformed: {line!r}; {fix}")
        expected[name] = digest.lower()
    unlisted = [name for name in REQUIRED_FILES if name not in expected]
    if unlisted:
        raise ExportError(f"{listing} does not cover {unlisted}; {fix}")
    for name, digest in sorted(expected.items()):
        path = root / name
        if not path.is_file():
            raise ExportError(f"{name} is missing from {root}; {fix}")
        actual = file_sha256(path)
        if actual != digest:
            raise ExportError(f"{name} in {root} fails its checksum (expected {digest[:12]}..., "
                              f"got {actual[:12]}...): the file was modified or damaged; {fix}")
    try:
        deploy = json.loads((root / DEPLOY_FILE).read_text())
    except json.JSONDecodeError as err:
        raise ExportError(f"{root / DEPLOY_FILE} is not valid JSON ({err}); {fix}") from err
    if deploy.get("format") != FORMAT or deploy.get("format_version") != FORMAT_VERSION:
        raise ExportError(f"{root / DEPLOY_FILE} is format {deploy.get('format')!r} version "
                          f"{deploy.get('format_version')!r}; this runtime reads {FORMAT!r} "
                          f"version {FORMAT_VERSION}")
    return deploy


def load_deploy(source: str | os.PathLike | Mapping[str, Any]) -> dict[str, Any]:
    """``deploy.json`` from an export folder (verified), a path to the file, or a dict."""
    if isinstance(source, Mapping):
        return dict(source)
    path = Path(source)
    if path.is_dir():
        return verify_export(path)
    return json.loads(path.read_text())


def _area_weights(n_in: int, n_out: int) -> np.ndarray:
    """``(n_out, n_in)`` box-filter weights: each output pixel averages the input it covers."""
    edges = np.arange(n_out + 1) * (n_in / n_out)
    lo, hi = edges[:-1, None], edges[1:, None]
    j = np.arange(n_in)[None, :]
    overlap = np.clip(np.minimum(hi, j + 1) - np.maximum(lo, j), 0.0, None)
    return (overlap / overlap.sum(1, keepdims=True)).astype(np.float32)


def prepare_frame(frame: np.ndarray, camera: Mapping[str, Any]) -> np.ndarray:
    """A raw camera frame -> the policy's input, as ``deploy.json``'s camera entry says.

    Crops to ``camera["crop"]`` (``y0, x0, height, width``; none for side and hand), then
    area-resizes to ``(height, width)``.

    Args:
        frame: uint8 ``(H, W, 3)`` RGB, e.g. 480x640 from the D435 colour stream.
        camera: one entry of ``deploy["cameras"]``.
    """
    frame = np.asarray(frame)
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise ValueError(f"camera {camera['name']!r}: a frame must be (H, W, 3), "
                         f"got {frame.shape}")
    crop = camera.get("crop")
    if crop:
        y0, x0, h, w = crop["y0"], crop["x0"], crop["height"], crop["width"]
        if y0 + h > frame.shape[0] or x0 + w > frame.shape[1]:
            raise ValueError(f"camera {camera['name']!r}: crop {h}x{w} at ({y0}, {x0}) does "
                             f"not fit a {frame.shape[0]}x{frame.shape[1]} frame")
        frame = frame[y0:y0 + h, x0:x0 + w]
    out_h, out_w = camera["height"], camera["width"]
    if frame.shape[:2] == (out_h, out_w):
        return np.ascontiguousarray(frame, dtype=np.uint8)
    rows = _area_weights(frame.shape[0], out_h)
    cols = _area_weights(frame.shape[1], out_w)
    out = np.einsum("oh,hwc,pw->opc", rows, frame.astype(np.float32), cols, optimize=True)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def _session(path: Path, threads: int):
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.log_severity_level = 3
    try:
        return ort.InferenceSession(str(path), sess_options=options, providers=["CPUExecutionProvider"])
    except Exception as err:  # onnxruntime's own error kinds (InvalidProtobuf, InvalidGraph, ...)
        raise ExportError(f"{path} is not a graph onnxruntime can load ({type(err).__name__}: "
                          f"{str(err).splitlines()[0][:160]}); export the checkpoint again "
                          "(`mgu export --run RUN --out EXPORT`)") from None


class PolicyRuntime:
    """Runs an exported policy one control step at a time (numpy + onnxruntime).

    Args:
        export_dir: a folder written by :func:`mgu_policy.export.writer.export`; its checksums are
            verified before anything is loaded.
        blank_missing: a camera missing from ``step``'s images (or given as None) is fed as an
            all-zero frame, as the occlusion augmentation showed in training (and, for models
            with ``missing_view="renormalise"``, its gate weight is zeroed). When False
            (default) a missing camera is an error.
        threads: onnxruntime intra-op threads (1: one core, no thread pool, steady latency).

    Raises:
        ExportError: see :func:`verify_export`; or the graph's inputs and outputs do not match
            ``deploy.json``.
    """

    def __init__(self, export_dir: str | os.PathLike, blank_missing: bool = False,
                 threads: int = 1) -> None:
        self.export_dir = Path(export_dir)
        self.deploy = verify_export(self.export_dir)
        self.blank_missing = bool(blank_missing)
        d = self.deploy
        self.kind: str = d["model"]["kind"]
        self.cameras: tuple[str, ...] = tuple(c["name"] for c in d["cameras"])
        self.image_shapes = {c["name"]: (c["height"], c["width"], 3) for c in d["cameras"]}
        self.task_names: tuple[str, ...] = tuple(d["tasks"])
        self.action_names: tuple[str, ...] = tuple(d["action"]["names"])
        self.low = np.asarray(d["action"]["low"], np.float32)
        self.high = np.asarray(d["action"]["high"], np.float32)
        self.control_period: float = float(d["control"]["period_s"])
        self._onehots = np.eye(len(self.task_names), dtype=np.float32)
        self._inputs = {s["name"]: s for s in d["onnx"]["inputs"]}
        self._outputs = [s["name"] for s in d["onnx"]["outputs"]]
        self._session = _session(self.export_dir / d["onnx"]["file"], threads)
        self._check_graph()
        self._renormalise = "present" in self._inputs
        try:
            stepper = runtime_class(self.kind)
        except ValueError as err:
            raise ExportError(f"deploy.json: {err}") from None
        self.stepper = stepper(d, self._run)
        self.reset()

    def _check_graph(self) -> None:
        got_in = {i.name: (i.type, list(i.shape)) for i in self._session.get_inputs()}
        want_in = {n: (_ORT_TYPES[s["dtype"]], s["shape"]) for n, s in self._inputs.items()}
        got_out = [o.name for o in self._session.get_outputs()]
        if got_in != want_in or got_out != self._outputs:
            raise ExportError(f"{self.deploy['onnx']['file']} does not match deploy.json: "
                              f"graph inputs {got_in}, outputs {got_out}; deploy.json says "
                              f"{want_in}, {self._outputs}")
        missing = [c for c in self.cameras if c not in self._inputs]
        if missing:
            raise ExportError(f"deploy.json cameras {missing} are not graph inputs")

    # ------------------------------------------------------------------ episode
    def reset(self) -> None:
        """Start an episode: zero the recurrent state, drop ACT's chunk buffers."""
        self.stepper.reset()
        self._step = 0
        self._telemetry: dict[str, np.ndarray] = {}

    def task_index(self, task: str | int) -> int:
        """A task name or index -> its index in the one-hot order (validated)."""
        if isinstance(task, str):
            if task not in self.task_names:
                raise ValueError(f"unknown task {task!r}; this export knows "
                                 f"{list(self.task_names)}")
            return self.task_names.index(task)
        if isinstance(task, bool) or not isinstance(task, int | np.integer):
            raise TypeError(f"task must be a name or an index, got {type(task).__name__}")
        if not 0 <= int(task) < len(self.task_names):
            raise ValueError(f"task index must be in [0, {len(self.task_names)}), got {task}")
        return int(task)

    def _frames(self, images: Mapping[str, np.ndarray | None]) -> tuple[dict, np.ndarray]:
        if not isinstance(images, Mapping):
            raise TypeError(f"images must be a dict {{camera: uint8 (H, W, 3)}}, got "
                            f"{type(images).__name__}")
        unknown = sorted(set(images) - set(self.cameras))
        if unknown:
            raise ValueError(f"unknown cameras {unknown}; this export takes {list(self.cameras)}")
        feeds, present = {}, np.ones(len(self.cameras), dtype=bool)
        for i, cam in enumerate(self.cameras):
            shape = self.image_shapes[cam]
            frame = images.get(cam)
            if frame is None:
                if not self.blank_missing:
                    raise ValueError(
                        f"camera {cam!r} is missing (got {sorted(images)}); every step needs "
                        f"{list(self.cameras)}, or build the runtime with blank_missing=True "
                        "to feed an all-zero frame")
                frame = np.zeros(shape, np.uint8)
                present[i] = False
            if not isinstance(frame, np.ndarray):
                raise TypeError(f"camera {cam!r}: expected a numpy uint8 array {shape}, got "
                                f"{type(frame).__name__}")
            if frame.dtype != np.uint8:
                raise ValueError(f"camera {cam!r}: image dtype {frame.dtype}, expected uint8 "
                                 f"{shape} (0-255 RGB, no scaling)")
            if frame.shape != shape:
                raise ValueError(f"camera {cam!r}: image shape {frame.shape}, expected {shape} "
                                 "(H, W, 3); crop and resize raw frames with prepare_frame")
            feeds[cam] = np.ascontiguousarray(frame)
        return feeds, present

    def _run(self, feeds: dict[str, np.ndarray]) -> list[np.ndarray]:
        outputs = self._session.run(self._outputs, feeds)
        for name, value in zip(self._outputs, outputs, strict=True):
            if not np.isfinite(value).all():
                raise NonFiniteOutputError(
                    f"the policy output {name!r} is not finite at step {self._step} "
                    f"({np.count_nonzero(~np.isfinite(value))} of {value.size} values); no "
                    "command was produced: stop the robot and check the export and the inputs")
        return outputs

    def step(self, images: Mapping[str, np.ndarray | None], task: str | int) -> np.ndarray:
        """One control step.

        Args:
            images: ``{camera: uint8 (H, W, 3)}`` for every camera of the export (see
                ``blank_missing``).
            task: the task name, or its index in ``deploy["tasks"]``.

        Returns:
            float32 ``(5,)``: waist, shoulder, elbow, wrist_angle (rad), gripper finger
            position (m), clipped to ``deploy["action"]["low"/"high"]``.

        Raises:
            ValueError, TypeError: bad images or task (the message names the camera, the
                shape or dtype received and the one expected).
            NonFiniteOutputError: the graph produced NaN/inf; the state is left unchanged.
        """
        feeds, present = self._frames(images)
        feeds["task"] = self._onehots[self.task_index(task)]
        if self._renormalise:
            feeds["present"] = present
        if "step" in self._inputs:  # a policy with an action baseline counts its steps
            feeds["step"] = np.asarray(self._step, dtype=np.int64)
        command, telemetry = self.stepper.step(feeds, self._step)
        self._step += 1
        raw = np.asarray(command, np.float32)
        clipped = np.clip(raw, self.low, self.high)
        telemetry["command_raw"] = raw
        telemetry["clipped"] = clipped != raw
        self._telemetry = telemetry
        return clipped

    def telemetry(self) -> dict[str, np.ndarray]:
        """The last step: ``gate_weights`` (V, D) for the MGU family (as
        ``MGUPolicy.telemetry()``), ``ensemble_count`` / ``ensemble_spread`` for ACT (as
        ``ACTPolicy.telemetry()``), and ``command_raw`` (before clipping) and ``clipped``
        (bool per action) for both; empty before the first step."""
        return {k: np.array(v, copy=True) for k, v in self._telemetry.items()}

    def camera(self, name: str) -> dict[str, Any]:
        """``deploy.json``'s entry for one camera (resolution, crop, field of view)."""
        for entry in self.deploy["cameras"]:
            if entry["name"] == name:
                return entry
        raise ValueError(f"unknown camera {name!r}; this export takes {list(self.cameras)}")
