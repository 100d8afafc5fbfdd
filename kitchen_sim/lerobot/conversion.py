"""`mgu convert DATA --to lerobot OUT`: episode files -> a LeRobotDataset v3.0 folder, atomically.

Episodes are numbered train first, then val (each in manifest order), so that `splits` in
info.json holds two ranges. Every frame keeps its action, its measured joints (as
`observation.state`) and its three images (PNG, lossless; `video=True` writes mp4s instead).
Everything is written into a hidden `.OUT.*.partial` folder beside OUT, renamed to OUT at the
end: OUT exists only once it is complete, and a killed conversion leaves only that folder.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from kitchen_sim.dataset import _umask, check_outside, read_manifest
from kitchen_sim.lerobot import layout as L
from kitchen_sim.lerobot.writer import DatasetWriter, pyarrow_modules
from kitchen_sim.lock import exclusive
from kitchen_sim.progress import progress_bar
from kitchen_sim.validation import validate, validation_refusal

PARTIAL = ".partial"  # suffix of the folder a conversion writes into before it is renamed to OUT


def _check_out(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        what = "a LeRobot dataset" if (out / L.INFO_PATH).exists() else "not an empty folder"
        raise ValueError(f"{out} already exists and is {what}; remove it or give a new folder as OUT")


def ordered(manifest: dict) -> list[dict]:
    """The manifest's episodes in LeRobot episode order: train, then val."""
    episodes = manifest["episodes"]
    return [e for e in episodes if e.get("split", "train") == "train"] + [e for e in episodes if e.get("split") == "val"]


def read_episode(path: Path, cameras: list[str]) -> dict:
    """What LeRobot's frames need from one episode file."""
    with h5py.File(path, "r") as f:
        return {"images": {cam: f[f"observations/images/{cam}"][()] for cam in cameras},
                "action": f["action"][()].astype(np.float32), "state": f["observations/qpos"][()].astype(np.float32),
                "task": str(f.attrs["task"]), "period": float(f.attrs["control_period"])}


def convert(data: Path, out: Path, *, video: bool = False, progress: bool = True) -> dict:
    """Write the dataset at `data` as a LeRobotDataset v3.0 at `out`.

    Args:
        video: store the images as one mp4 per camera (lossy, see `kitchen_sim.lerobot.video`)
            instead of lossless PNG `image` features.
        progress: show a progress bar on stderr.

    Returns:
        A summary: out, episodes, frames, splits, video, seconds.

    Raises:
        ValueError: `data` fails `mgu validate` (the message lists its problems), `out` exists
            and is not empty, or pyarrow (PyAV for `video`) is missing.
        FileNotFoundError: `data` is not a dataset.
    """
    pyarrow_modules()
    data, out, start = Path(data), Path(out), time.perf_counter()
    check_outside(out, data, "the output folder")
    _check_out(out)
    bad = validate(data)
    if bad:
        raise ValueError(validation_refusal(data, bad, "converted"))
    manifest = read_manifest(data)
    entries = ordered(manifest)
    if not entries:
        raise ValueError(f"{data} holds no episodes; record some with `mgu demos --out {data}`")
    out.parent.mkdir(parents=True, exist_ok=True)
    with exclusive(out.with_name(f".{out.name}.lock"), f"mgu convert {data} --to lerobot {out}"):
        # under the lock no other convert into `out` runs: a partial folder left is a killed run's
        for stale in out.parent.glob(f".{out.name}.*{PARTIAL}"):
            shutil.rmtree(stale, ignore_errors=True)
        return _convert(data, out, manifest, entries, video, progress, start)


def _convert(data: Path, out: Path, manifest: dict, entries: list[dict], video: bool, progress: bool,
             start: float) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=PARTIAL, dir=out.parent))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700: give it the mode mkdir would
    try:
        writer = DatasetWriter(tmp, manifest, video)
        with progress_bar(len(entries), "convert", unit="episode", disable=not progress) as bar:
            for entry in entries:
                writer.add(entry, read_episode(data / entry["file"], writer.cameras))
                bar.update(1)
        writer.finish()
        if out.exists():
            out.rmdir()  # an empty folder (checked above)
        os.rename(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    n_val = sum(e.get("split") == "val" for e in entries)
    return {"out": str(out), "episodes": len(entries), "frames": writer.frames,
            "splits": L.splits(len(entries) - n_val, n_val), "video": video,
            "seconds": round(time.perf_counter() - start, 1)}
