"""Episode files (docs/dataset_format.md) -> in-RAM tensors, splits, normaliser and batches."""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import torch

from mgu_policy.policy import Batch
from mgu_policy.robot.hashing import file_sha256

SCHEMA_VERSION = 1
MIN_STD = 1e-4


@dataclass(frozen=True)
class DatasetMeta:
    """What a dataset says about its inputs, read from ``manifest.json``."""

    camera_names: tuple[str, ...]
    image_shapes: dict[str, tuple[int, int]]
    action_names: tuple[str, ...]
    task_names: tuple[str, ...]

    @property
    def action_dim(self) -> int:
        return len(self.action_names)

    def config_fields(self) -> dict[str, Any]:
        """The input-group fields of a model config that this dataset fixes."""
        return {
            "camera_names": self.camera_names,
            "image_shapes": dict(self.image_shapes),
            "action_dim": self.action_dim,
            "num_tasks": len(self.task_names),
            "task_names": self.task_names,
        }


@dataclass
class EpisodeData:
    """Episodes of one split, padded to the longest, as tensors on the CPU."""

    images: dict[str, torch.Tensor]  # camera -> uint8 (N, T, H, W, 3)
    task: torch.Tensor  # int64 (N,)
    action: torch.Tensor  # float32 (N, T, A), physical units unless normalised
    mask: torch.Tensor  # bool (N, T)
    files: list[str]
    layout: torch.Tensor | None = None  # float32 (N, T, L) privileged layout targets, or None
    weights: torch.Tensor | None = None  # float32 (N, T, A) per-entry action-loss weights, or None

    def __len__(self) -> int:
        return int(self.task.shape[0])

    def task_step_mean(self, task: int) -> tuple[torch.Tensor, torch.Tensor]:
        """The mean action ``(T, A)`` at each step over `task`'s episodes real there, and how many
        they are ``(T, 1)`` (0 past the task's longest episode, where the mean is 0)."""
        mine = self.task == task
        actions, mask = self.action[mine], self.mask[mine].unsqueeze(-1).float()  # (n_t, T, A), (n_t, T, 1)
        count = mask.sum(dim=0)
        return (actions * mask).sum(dim=0) / count.clamp_min(1), count

    def normalised(self, mean: torch.Tensor, std: torch.Tensor) -> EpisodeData:
        """A view with actions mapped to (a - mean) / std (padding stays zero)."""
        action = (self.action - mean) / std * self.mask.unsqueeze(-1)
        return EpisodeData(self.images, self.task, action, self.mask, self.files, self.layout, self.weights)

    def with_layout(self, mean: torch.Tensor, std: torch.Tensor) -> EpisodeData:
        """A view with the layout targets standardised to (x - mean) / std (padding zero)."""
        if self.layout is None:
            return self
        layout = (self.layout - mean) / std * self.mask.unsqueeze(-1)
        return EpisodeData(self.images, self.task, self.action, self.mask, self.files, layout, self.weights)

    def with_weights(self, table: torch.Tensor) -> EpisodeData:
        """A view whose ``weights`` are ``table[task]`` ``(N, T, A)`` (see :func:`step_weights`)."""
        return self.with_entry_weights(table[self.task][:, :self.action.shape[1]])

    def with_entry_weights(self, weights: torch.Tensor) -> EpisodeData:
        """A view whose ``weights`` are ``weights`` ``(N, T, A)``, zero on padding steps."""
        weights = weights * self.mask.unsqueeze(-1)
        return EpisodeData(self.images, self.task, self.action, self.mask, self.files, self.layout, weights)


def read_manifest(data_dir: str | os.PathLike) -> dict[str, Any]:
    """Load and sanity-check ``DIR/manifest.json``."""
    path = Path(data_dir) / "manifest.json"
    if not path.is_file():
        raise FileNotFoundError(f"no manifest at {path}: is {data_dir} a dataset folder written "
                                "by `mgu demos`? (the manifest is written last)")
    try:
        manifest = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{path} is not valid JSON ({err}); regenerate with `mgu demos`") from err
    if not isinstance(manifest, dict):
        raise ValueError(f"{path} must hold a JSON object, got {type(manifest).__name__}; regenerate with `mgu demos`")
    version = manifest.get("schema_version")
    if version != SCHEMA_VERSION:
        raise ValueError(f"{path}: schema_version must be {SCHEMA_VERSION}, got {version!r}")
    for key in ("task_names", "cameras", "action_names", "episodes"):
        if key not in manifest:
            raise ValueError(f"{path} lacks the key {key!r}; regenerate with `mgu demos`")
    if not isinstance(manifest["episodes"], list):
        raise ValueError(f"{path}: 'episodes' must be a list; regenerate with `mgu demos`")
    for i, e in enumerate(manifest["episodes"]):
        file = e.get("file") if isinstance(e, dict) else None
        if not isinstance(file, str) or not file or Path(file).is_absolute() or ".." in Path(file).parts:
            raise ValueError(f"{path}: episode {i} needs a 'file' path inside the dataset folder, got {e!r}; "
                             "regenerate with `mgu demos`")
    return manifest


def dataset_fingerprint(data_dir: str | os.PathLike) -> str:
    """A short hash of what a dataset holds: every episode's file, checksum and split, its
    cameras, actions and tasks (two datasets with equal fingerprints train the same model)."""
    manifest = read_manifest(data_dir)
    episodes = sorted((e["file"], e["sha256"], e.get("split", "train")) for e in manifest["episodes"])
    body = [episodes, manifest["cameras"], manifest["action_names"], manifest["task_names"]]
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()[:16]


def dataset_recipe(data_dir: str | os.PathLike) -> dict:
    """What a dataset was made from rather than its bits: its manifest without the episode list
    (tasks, cameras, actions, the generator's noise and layout settings) and its episode count
    per task and split.

    The same `mgu demos` (or `mgu rerender`) command gives the same recipe on every machine,
    wherever the data lies, while the files' bits (`dataset_fingerprint`) can differ between
    kinds of CPU in their last floating-point digits. A change of the expert's or the
    simulator's code leaves the recipe as it is: that is the code fingerprint's to catch."""
    manifest = read_manifest(data_dir)
    if "rerender" in manifest:  # a re-rendered copy: its randomisation, not where its source lay or its bits
        manifest = {**manifest, "rerender": {k: v for k, v in manifest["rerender"].items()
                                             if k not in ("source", "source_fingerprint")}}
    counts: dict[str, dict[str, int]] = {}
    for e in manifest["episodes"]:
        per_split, split = counts.setdefault(e["task"], {}), e.get("split", "train")
        per_split[split] = per_split.get(split, 0) + 1
    return {**{k: v for k, v in manifest.items() if k != "episodes"}, "episodes_per_task": counts}


def read_meta(data_dir: str | os.PathLike) -> DatasetMeta:
    """Cameras (in order), image shapes, action names and task names of a dataset."""
    manifest = read_manifest(data_dir)
    cameras = manifest["cameras"]
    return DatasetMeta(
        camera_names=tuple(cameras),
        image_shapes={k: (int(v["height"]), int(v["width"])) for k, v in cameras.items()},
        action_names=tuple(manifest["action_names"]),
        task_names=tuple(manifest["task_names"]),
    )


def check_compatible(meta: DatasetMeta, config: Any) -> None:
    """Raise a ValueError naming every input field where the data and the config disagree."""
    problems = []
    for name, value in meta.config_fields().items():
        expected = getattr(config, name, None)
        if expected is None:
            continue
        if name == "image_shapes":
            value = {k: tuple(v) for k, v in value.items()}
            expected = {k: tuple(v) for k, v in expected.items()}
        elif isinstance(value, tuple):
            expected = tuple(expected)
        if value != expected:
            problems.append(f"{name}: data has {value}, config has {expected}")
    if problems:
        raise ValueError("dataset does not match the model config (" + "; ".join(problems) +
                         "); train a new model on this data or use data recorded with the "
                         "config's cameras")


def _read_episode(path: Path, meta: DatasetMeta) -> tuple[dict[str, Any], Any, str]:
    with h5py.File(path, "r") as f:
        images = {}
        for cam in meta.camera_names:
            key = f"observations/images/{cam}"
            if key not in f:
                raise ValueError(f"{path} has no dataset /{key}; cameras in the manifest are "
                                 f"{list(meta.camera_names)}")
            images[cam] = f[key][()]
        if "action" not in f or "task" not in f.attrs:
            raise ValueError(f"{path} has no /action dataset or no 'task' attribute: not an episode file of "
                             "docs/dataset_format.md; regenerate it with `mgu demos`")
        action, task = f["action"][()], f.attrs["task"]
    steps = len(action)
    for cam, frames in images.items():
        expected = (steps, *meta.image_shapes[cam], 3)
        if frames.shape != expected or frames.dtype.name != "uint8":
            raise ValueError(f"{path}: /observations/images/{cam} must be uint8 {expected}, "
                             f"got {frames.dtype} {frames.shape}")
    if action.shape != (steps, meta.action_dim):
        raise ValueError(f"{path}: /action must be ({steps}, {meta.action_dim}), "
                         f"got {action.shape}")
    return images, action, str(task)


LayoutFn = Callable[[Path], "object"]
"""An episode file -> its privileged layout targets, float ``(T, L)`` (numpy or torch)."""


def load_split(data_dir: str | os.PathLike, split: str, *, verify: bool = True,
               layout_fn: LayoutFn | None = None) -> EpisodeData:
    """Read every episode of ``split`` ("train" or "val") as recorded in the manifest.

    Args:
        data_dir: the dataset folder.
        split: which recorded split.
        verify: check each file's sha256 against the manifest first.
        layout_fn: when given, called on every episode file for its layout targets ``(T, L)``
            (the top floor passes one that reads the stored simulator state), kept as
            ``EpisodeData.layout``.

    Raises:
        FileNotFoundError: a file listed in the manifest is missing.
        ValueError: a file that is corrupt or unreadable, mismatching the manifest or of an
            unknown task.
    """
    data_dir = Path(data_dir)
    manifest, meta = read_manifest(data_dir), read_meta(data_dir)
    entries = [e for e in manifest["episodes"] if e.get("split") == split]
    episodes = []
    for entry in entries:
        path = data_dir / entry["file"]
        if not path.is_file():
            raise FileNotFoundError(f"{path} is listed in the manifest but missing; "
                                    "regenerate it with `mgu demos`")
        if verify and file_sha256(path) != entry["sha256"]:
            raise ValueError(f"{path}: sha256 differs from manifest.json (file corrupt or "
                             "rewritten); run `mgu validate` and regenerate it with `mgu demos`")
        try:
            images, action, task = _read_episode(path, meta)
        except OSError as err:  # h5py's errors: truncated file, not HDF5, unreadable dataset
            raise ValueError(f"episode {path} is unreadable: {err}; run `mgu validate {data_dir}` "
                             "and regenerate it with `mgu demos`") from err
        if task not in meta.task_names:
            raise ValueError(f"{path}: task {task!r} is not in task_names {list(meta.task_names)}")
        layout = None
        if layout_fn is not None:
            layout = torch.as_tensor(layout_fn(path), dtype=torch.float32)
            if layout.dim() != 2 or layout.shape[0] != len(action):
                raise ValueError(f"{path}: layout targets must be ({len(action)}, L), got "
                                 f"{tuple(layout.shape)}")
        episodes.append((images, action, meta.task_names.index(task), entry["file"], layout))
    steps = max((len(e[1]) for e in episodes), default=0)
    n = len(episodes)
    data = EpisodeData(
        images={cam: torch.zeros(n, steps, *meta.image_shapes[cam], 3, dtype=torch.uint8)
                for cam in meta.camera_names},
        task=torch.tensor([e[2] for e in episodes], dtype=torch.int64),
        action=torch.zeros(n, steps, meta.action_dim),
        mask=torch.zeros(n, steps, dtype=torch.bool),
        files=[e[3] for e in episodes],
    )
    if layout_fn is not None and episodes:
        data.layout = torch.zeros(n, steps, episodes[0][4].shape[1])
    for i, (images, action, _, _, layout) in enumerate(episodes):
        length = len(action)
        for cam in meta.camera_names:
            data.images[cam][i, :length] = torch.from_numpy(images[cam])
        data.action[i, :length] = torch.from_numpy(action).float()
        data.mask[i, :length] = True
        if layout is not None:
            data.layout[i, :length] = layout
    return data


def layout_stats(data: EpisodeData) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean and std ``(L,)`` of the layout targets over the real steps (std floored at 1e-4)."""
    if data.layout is None:
        raise ValueError("this split has no layout targets")
    values = data.layout[data.mask]
    return values.mean(dim=0), values.std(dim=0, correction=0).clamp_min(MIN_STD)


def action_stats(data: EpisodeData, mode: str = "global") -> tuple[torch.Tensor, torch.Tensor]:
    """The normaliser ``(mean, std)``, each ``(A,)``, of the real steps (std floored at 1e-4).

    ``mode`` (a config's ``action_normalisation``): ``global``: the mean and std of every step;
    ``within_task``: the same mean, and the pooled within-task std (the root of the step-weighted
    mean of each task's variance about its own mean); ``raw``: mean 0, std 1 (physical units).

    Raises:
        ValueError: no real steps, or an unknown ``mode``.
    """
    if not bool(data.mask.any()):
        raise ValueError("cannot compute action statistics: the training split has no steps")
    actions = data.action[data.mask]  # (steps, A)
    if mode == "raw":
        return torch.zeros(actions.shape[1]), torch.ones(actions.shape[1])
    if mode == "global":
        return actions.mean(dim=0), actions.std(dim=0, correction=0).clamp_min(MIN_STD)
    if mode != "within_task":
        raise ValueError(f"action normalisation must be 'global', 'within_task' or 'raw', got {mode!r}")
    step_task = data.task.unsqueeze(1).expand_as(data.mask)[data.mask]  # (steps,)
    within = sum(((actions[step_task == t] - actions[step_task == t].mean(dim=0)) ** 2).sum(dim=0)
                 for t in step_task.unique())
    return actions.mean(dim=0), (within / len(actions)).sqrt().clamp_min(MIN_STD)


def batches(
    data: EpisodeData,
    batch_size: int,
    *,
    generator: torch.Generator | None = None,
    device: str | torch.device = "cpu",
) -> Iterator[Batch]:
    """Batches in the :data:`~mgu_policy.policy.Batch` format; shuffled when a generator is
    given, in file order otherwise. The last batch may be smaller."""
    n = len(data)
    order = torch.randperm(n, generator=generator) if generator is not None else torch.arange(n)
    for start in range(0, n, batch_size):
        idx = order[start:start + batch_size]
        batch = {
            "images": {cam: x[idx].to(device) for cam, x in data.images.items()},
            "task": data.task[idx].to(device),
            "action": data.action[idx].to(device),
            "mask": data.mask[idx].to(device),
        }
        if data.layout is not None:
            batch["layout"] = data.layout[idx].to(device)
        if data.weights is not None:
            batch["weights"] = data.weights[idx].to(device)
        yield batch


def hidden_resets(mask: torch.Tensor, prob: float, generator: torch.Generator) -> torch.Tensor:
    """Where training forgets the recurrent state (``hidden_reset_prob``): ``(B, T)`` floats, 0
    before a step whose h_{t-1} is set to zero, else 1, each step drawn with chance ``prob``
    from ``generator`` (on the CPU). The first step always starts from zero, so it is 1 there."""
    keep = (torch.rand(mask.shape, generator=generator) >= prob).to(torch.float32)
    keep[:, 0] = 1.0
    return keep


def crop_windows(batch: Batch, window: int, warmup: int, generator: torch.Generator) -> Batch:
    """Truncated training sequences: each sequence of ``batch`` cut to a random window.

    For each sequence a start s is drawn uniformly among its real steps' valid starts (0 to
    length - ``window``; 0 when it is shorter); the cut keeps steps s - w .. s + window - 1,
    w = min(``warmup``, s), and marks the w warm-up steps as not real (``mask`` False: they run
    the recurrence, they carry no loss). Every sequence of the batch is padded to the longest
    cut, and ``time`` holds each kept step's index in its episode. With ``window`` at least the
    episode's length the batch comes back unchanged.

    Args:
        batch: a :data:`~mgu_policy.policy.Batch` of whole episodes (``layout`` optional).
        window: steps with a loss per sequence (>= 1).
        warmup: steps before the window that only warm the recurrent state up.
        generator: draws the starts (on the CPU).
    """
    mask = batch["mask"]
    b, steps = mask.shape
    if window >= steps:
        return batch
    lengths = mask.sum(dim=1).cpu()
    starts = [int(torch.randint(0, max(int(n) - window, 0) + 1, (1,), generator=generator)) for n in lengths]
    cuts = [(s - min(warmup, s), s, min(s + window, steps)) for s in starts]
    span = max(end - begin for begin, _, end in cuts)

    def cut(x: torch.Tensor) -> torch.Tensor:
        out = x.new_zeros((b, span, *x.shape[2:]))
        for i, (begin, _, end) in enumerate(cuts):
            out[i, :end - begin] = x[i, begin:end]
        return out

    new_mask = cut(mask)
    for i, (begin, start, _) in enumerate(cuts):
        new_mask[i, :start - begin] = False
    time = batch.get("time", torch.arange(steps, device=mask.device).expand(b, steps))
    out = {**batch, "action": cut(batch["action"]), "mask": new_mask, "time": cut(time)}
    for key in ("images", "features"):  # the frames, or a frozen encoder's features of them
        if key in batch:
            out[key] = {cam: cut(x) for cam, x in batch[key].items()}
    for key in ("layout", "weights"):
        if key in batch:
            out[key] = cut(batch[key])
    return out
