"""Episode files: write one atomically (HDF5) and keep the manifest (`kitchen_sim.validation` checks them).

The layout is documented in docs/dataset_format.md (ACT/ALOHA style, one HDF5 per episode).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.image_scale import camera_shapes
from kitchen_sim.recording_settings import RecordingSettings

SCHEMA_VERSION = 1
MANIFEST = "manifest.json"


@dataclass
class Episode:
    """One recorded episode, in memory."""

    task: str
    seed: int
    images: dict[str, np.ndarray]  # camera -> uint8 (T, H, W, 3)
    qpos_obs: np.ndarray  # (T, 5) measured joint state
    action: np.ndarray  # (T, 5)
    sim_qpos: np.ndarray  # (T, nq)
    sim_qvel: np.ndarray  # (T, nv)
    sim_time: np.ndarray  # (T,)
    success: bool
    stages: dict[str, bool]
    phases: list[str] = field(default_factory=list)
    noise_std: float = 0.0  # rad on the executed arm targets (recovery demos); labels stay clean
    noise_corr_steps: float = 0.0  # the noise's correlation time in control steps (0: white)
    layout_spread: float = 1.0  # the objects' position range in units of the benchmark's (1)
    image_scale: float = 1.0  # the images' size in units of the benchmark's (`kitchen_sim.image_scale`)
    grasp_miss_rate: float = 0.0  # the dataset's chance of a pushed-off first grasp (`kitchen_sim.grasp_miss`)
    grasp_miss_offset: list[float] | None = None  # this episode's tool-point offset (m), None if it had none
    protocol: int = 1  # which starting layouts (`kitchen_sim.protocols`)
    error: str | None = None  # why an episode stopped early (never saved)


def episode_path(task: str, seed: int) -> str:
    return f"{task}/episode_{seed:06d}.hdf5"


def versions() -> dict[str, str]:
    """The versions recorded in every episode file (older files also name dm_control)."""
    from importlib.metadata import version

    import mujoco

    return {"package": version("mgu-kitchen"), "mujoco": mujoco.__version__,
            "numpy": np.__version__, "h5py": h5py.__version__}


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: Path, write) -> None:
    """Call `write(tmp_path)`, then rename the temporary file onto `path` (never half-written)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600: give it the mode open() would
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError) and exc.errno is not None and exc.filename is None:
            raise OSError(exc.errno, exc.strerror, str(path)) from exc  # name the file that failed
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """Write `text` to `path` through `atomic_write_bytes`: the previous file or the new one, never half."""
    atomic_write_bytes(Path(path), lambda tmp: tmp.write_text(text))


def hdf5_image(fill) -> bytes:
    """The bytes of the HDF5 file that `fill(f)` writes, built in memory.

    HDF5's in-memory (core) driver gives exactly the bytes a file on disk would hold; writing
    them with plain file I/O afterwards turns a full disk into an `OSError` (ENOSPC) instead of
    an HDF5 flush failure that can crash the process when it exits.
    """
    f = h5py.File(f"episode-{uuid.uuid4().hex}", "w", driver="core", backing_store=False)
    try:
        fill(f)
        f.flush()
        return f.id.get_file_image()
    finally:
        f.close()


def write_episode(root: Path, ep: Episode) -> Path:
    """Write `ep` under `root` atomically; returns its path."""
    path = Path(root) / episode_path(ep.task, ep.seed)

    def fill(f: h5py.File) -> None:
        _write_images(f, ep.images)
        f["observations/qpos"] = ep.qpos_obs.astype(np.float32)
        f["action"] = ep.action.astype(np.float32)
        f["sim/qpos"] = ep.sim_qpos.astype(np.float64)
        f["sim/qvel"] = ep.sim_qvel.astype(np.float64)
        f["sim/time"] = ep.sim_time.astype(np.float64)
        a = f.attrs
        a["schema_version"] = SCHEMA_VERSION
        a["task"] = ep.task
        a["task_index"] = C.TASK_NAMES.index(ep.task)
        a["task_names"] = json.dumps(list(C.TASK_NAMES))
        a["seed"] = ep.seed
        a["success"] = bool(ep.success)
        a["stages"] = json.dumps({k: bool(v) for k, v in ep.stages.items()})
        a["control_period"] = C.CONTROL_PERIOD
        a["cameras"] = json.dumps(camera_specs(ep.image_scale))
        a["action_names"] = json.dumps(list(C.ACTION_NAMES))
        a["action_low"] = C.ACTION_LOW
        a["action_high"] = C.ACTION_HIGH
        a["expert_phases"] = json.dumps(ep.phases)
        a["versions"] = json.dumps(versions())
        if ep.noise_std > 0:  # absent on nominal demos, whose files stay as they always were
            a["action_noise_std"] = float(ep.noise_std)
        if ep.noise_corr_steps > 0:  # absent on white-noise demos, whose files stay as they were
            a["action_noise_corr_steps"] = float(ep.noise_corr_steps)
        if ep.layout_spread != 1.0:  # absent on the benchmark's layouts
            a["layout_spread"] = float(ep.layout_spread)
        if ep.image_scale != 1.0:  # absent on the benchmark's image sizes
            a["image_scale"] = float(ep.image_scale)
        if ep.grasp_miss_rate > 0:  # absent on demos without missed grasps
            a["grasp_miss_rate"] = float(ep.grasp_miss_rate)
            a["grasp_miss_offset"] = json.dumps(ep.grasp_miss_offset)
        if ep.protocol != 1:  # absent on protocol 1's episodes, whose files stay as they were
            a["protocol"] = int(ep.protocol)

    image = hdf5_image(fill)
    atomic_write_bytes(path, lambda tmp: tmp.write_bytes(image))
    return path


def _write_images(f: h5py.File, images: dict[str, np.ndarray]) -> None:
    for cam in C.CAMERAS:
        f.create_dataset(f"observations/images/{cam}", data=images[cam], compression="gzip", compression_opts=4,
                         chunks=(1, *images[cam].shape[1:]))


def copy_episode(src: Path, dst: Path, images: dict[str, np.ndarray], attrs: dict) -> Path:
    """Write `dst` atomically: the episode file `src` with new camera images and extra attributes.

    Every other dataset and attribute is copied as it is (actions, joint states, simulator
    state, labels), so the copy differs from `src` only in its images and in `attrs`.

    Args:
        images: camera -> uint8 (T, H, W, 3), T as in `src`.
        attrs: root attributes to add (or replace).

    Returns:
        `dst`.
    """

    def fill(f: h5py.File) -> None:
        with h5py.File(src, "r") as source:
            for name in source:
                if name != "observations":
                    source.copy(source[name], f, name)
            for name in source["observations"]:
                if name != "images":
                    source.copy(source[f"observations/{name}"], f.require_group("observations"), name)
            _write_images(f, images)
            f.attrs.update(dict(source.attrs))
            f.attrs.update(attrs)

    image = hdf5_image(fill)
    atomic_write_bytes(Path(dst), lambda tmp: tmp.write_bytes(image))
    return Path(dst)


def camera_specs(image_scale: float = 1.0) -> dict[str, dict]:
    """Each camera's image height, width and vertical field of view (degrees) at `image_scale`."""
    shapes = camera_shapes(image_scale)
    return {cam: {"height": shapes[cam][0], "width": shapes[cam][1], "fovy": C.CAMERA_FOVY} for cam in C.CAMERAS}


def write_manifest(root: Path, entries: list[dict], recording: RecordingSettings | None = None,
                   extra: dict | None = None) -> Path:
    """Write `manifest.json` under `root` atomically, episodes sorted by task order and seed.

    Args:
        entries: one per episode file, as in docs/dataset_format.md.
        recording: how every episode was recorded (`RecordingSettings`; None: nominal demos). The
            noise std is always written; its correlation time only when > 0, the layout spread and
            image scale only when not 1, the grasp miss rate only when > 0.
        extra: more top-level keys (a re-rendered dataset's `rerender` record).

    Returns:
        The manifest's path.
    """
    r = recording or RecordingSettings()
    entries = sorted(entries, key=lambda e: (C.TASK_NAMES.index(e["task"]), e["seed"]))
    body = {"schema_version": SCHEMA_VERSION, "task_names": list(C.TASK_NAMES), "cameras": camera_specs(r.image_scale),
            "action_names": list(C.ACTION_NAMES), "action_noise_std": r.noise_std,
            **({"action_noise_corr_steps": r.noise_corr_steps} if r.noise_corr_steps > 0 else {}),
            **({"layout_spread": r.layout_spread} if r.layout_spread != 1.0 else {}),
            **({"image_scale": r.image_scale} if r.image_scale != 1.0 else {}),
            **({"grasp_miss_rate": r.grasp_miss_rate} if r.grasp_miss_rate > 0 else {}),
            **({"protocol": r.protocol} if r.protocol != 1 else {}), **(extra or {}),
            "episodes": entries}
    path = Path(root) / MANIFEST
    atomic_write_bytes(path, lambda tmp: tmp.write_text(json.dumps(body, indent=1)))
    return path


def read_manifest(root: Path) -> dict:
    """The parsed `manifest.json` of the dataset at `root`.

    Raises:
        FileNotFoundError: `root` holds no manifest.
        ValueError: the manifest is not valid JSON.
    """
    path = Path(root) / MANIFEST
    if not path.exists():
        if Path(root).name.endswith(".partial"):  # `mgu rerender`'s folder while it writes
            raise FileNotFoundError(f"{path} is missing: {root} is an unfinished `mgu rerender` output; run the same "
                                    "`mgu rerender` command again to finish it (the dataset appears without .partial)")
        raise FileNotFoundError(f"{path} is missing: {root} is not a dataset (make one with `mgu demos --out {root}`)")
    try:
        manifest = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not valid JSON ({exc}); regenerate it with `mgu demos --out {root}`") from exc
    check_manifest_shape(manifest, path)
    return manifest


def check_outside(out: Path, data: Path, flag: str = "--out") -> None:
    """Refuse an output folder that is the dataset ``data`` or lies inside it.

    Raises:
        ValueError: one line naming both folders and the fix.
    """
    out, data = Path(out).resolve(), Path(data).resolve()
    if out == data or data in out.parents:
        raise ValueError(f"{flag} {out} is the dataset {data} or inside it; give a folder beside the dataset")


def check_manifest_shape(manifest, path: Path) -> None:
    """A manifest is an object whose ``episodes`` is a list of objects, each with a ``file`` that is
    a relative path inside the dataset folder (``..`` or an absolute path is refused, never followed).

    Raises:
        ValueError: one line naming the file and the first thing of the wrong shape.
    """
    fix = f"regenerate it with `mgu demos --out {Path(path).parent}`"
    if not isinstance(manifest, dict):
        raise ValueError(f"{path} must hold a JSON object, got {type(manifest).__name__}; {fix}")
    episodes = manifest.get("episodes")
    if not isinstance(episodes, list):
        raise ValueError(f"{path}: 'episodes' must be a list, got {type(episodes).__name__}; {fix}")
    for i, e in enumerate(episodes):
        file = e.get("file") if isinstance(e, dict) else None
        if not isinstance(file, str) or not file:
            raise ValueError(f"{path}: episode {i} must be an object with a 'file' path, got {e!r}; {fix}")
        parts = Path(file).parts
        if Path(file).is_absolute() or ".." in parts:
            raise ValueError(f"{path}: episode {i}'s file {file!r} leaves the dataset folder; refused ({fix})")


def episode_recording(path: Path) -> RecordingSettings:
    """How an episode file was recorded (`RecordingSettings`; the defaults for nominal demos, whose
    files carry none of the attributes)."""
    with h5py.File(path, "r") as f:
        return RecordingSettings.stored(f.attrs)


def manifest_recording(manifest: dict) -> RecordingSettings:
    """`episode_recording` for a whole dataset, from its parsed manifest."""
    return RecordingSettings.stored(manifest)
