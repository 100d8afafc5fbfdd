"""Load a converted dataset with LeRobot itself and compare every frame with its HDF5 source.

Runs in the LeRobot virtual environment that scripts/verify_lerobot.sh builds (it imports
nothing from this project): `LeRobotDataset(repo_id, root=...)` offline, then for each frame
the action, the state, the three images and the task; the action chunks that `delta_timestamps`
returns (episode boundaries and padding); the statistics against numpy. With --video, the
same with the mp4 images, whose error is measured, not required to be zero.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from importlib.metadata import version
from pathlib import Path

import h5py
import numpy as np

os.environ.setdefault("HF_HUB_OFFLINE", "1")  # the dataset is local: never ask the hub

from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

REPO_ID = "local/mgu_kitchen"  # any name: with root= the files are read from there
CAMERAS = ("top", "side", "hand")
CHUNK = [k / 10 for k in range(5)]  # 5 actions from t on, at 10 fps
WHAT = {"action": "frames: `action`", "state": "frames: `observation.state`",
        "images": "frames: any of the three images (every pixel)", "task": "frames: `task_index` or `task`",
        "index": "frames: `frame_index` or `episode_index`", "split": "episodes: split (`splits` range)"}


def sources(data: Path) -> dict[str, dict]:
    """Every episode file of the dataset, read with h5py: file -> arrays and task."""
    out = {}
    for entry in json.loads((data / "manifest.json").read_text())["episodes"]:
        with h5py.File(data / entry["file"], "r") as f:
            out[entry["file"]] = {"action": f["action"][()], "state": f["observations/qpos"][()],
                                  "task": str(f.attrs["task"]), "split": entry["split"],
                                  **{cam: f[f"observations/images/{cam}"][()] for cam in CAMERAS}}
    return out


def made_by(data: Path) -> str:
    """The `mgu demos` command that wrote the dataset (from its demos_config.json)."""
    config = data / "demos_config.json"
    return json.loads(config.read_text())["command"] if config.exists() else "unknown"


def to_uint8(image) -> np.ndarray:
    """LeRobot's (3, H, W) float in [0, 1] -> (H, W, 3) uint8."""
    return np.round(image.numpy().transpose(1, 2, 0) * 255).astype(np.uint8)


def check_frames(ds: LeRobotDataset, src: dict[str, dict], task_names: list[str], exact_images: bool) -> dict:
    """Compare every frame of `ds` with the source; returns counts of mismatches and image errors."""
    bad = {"action": 0, "state": 0, "images": 0, "task": 0, "index": 0, "split": 0}
    errors, frames = [], 0
    splits = {name: range(*map(int, r.split(":"))) for name, r in ds.meta.info["splits"].items()}
    for ep in ds.meta.episodes:
        s = src[ep["source_file"]]
        if ep["episode_index"] not in splits[s["split"]]:
            bad["split"] += 1
        for t, i in enumerate(range(ep["dataset_from_index"], ep["dataset_to_index"])):
            item, frames = ds[i], frames + 1
            bad["action"] += not np.array_equal(item["action"].numpy(), s["action"][t])
            bad["state"] += not np.array_equal(item["observation.state"].numpy(), s["state"][t])
            bad["task"] += (item["task_index"].item() != task_names.index(s["task"])
                            or item["task"] != ep["tasks"][0])
            bad["index"] += (item["frame_index"].item(), item["episode_index"].item()) != (t, ep["episode_index"])
            for cam in CAMERAS:
                diff = np.abs(to_uint8(item[f"observation.images.{cam}"]).astype(int) - s[cam][t])
                errors.append(diff.mean())
                bad["images"] += exact_images and bool(diff.any())
    return {"frames": frames, "mismatches": bad, "image_mae": float(np.mean(errors)), "image_mae_max": float(np.max(errors))}


def check_chunks(root: Path, src: dict[str, dict]) -> int:
    """Frames whose 5-action chunk (delta_timestamps) differs from the source's, padding included."""
    ds = LeRobotDataset(REPO_ID, root=root, delta_timestamps={"action": CHUNK})
    wrong = 0
    for ep in ds.meta.episodes:
        action = src[ep["source_file"]]["action"]
        for t, i in enumerate(range(ep["dataset_from_index"], ep["dataset_to_index"])):
            item = ds[i]
            idx = np.minimum(np.arange(t, t + len(CHUNK)), len(action) - 1)
            pad = np.arange(t, t + len(CHUNK)) >= len(action)
            wrong += not (np.array_equal(item["action"].numpy(), action[idx])
                          and np.array_equal(item["action_is_pad"].numpy(), pad))
    return wrong


def check_stats(ds: LeRobotDataset, src: dict[str, dict]) -> float:
    """Largest difference between meta/stats.json (as LeRobot loads it) and numpy's statistics."""
    action = np.concatenate([s["action"] for s in src.values()]).astype(np.float64)
    top = np.concatenate([s["top"] for s in src.values()]).reshape(-1, 3) / 255.0
    stats = ds.meta.stats
    gaps = [np.abs(stats["action"]["mean"] - action.mean(0)).max(), np.abs(stats["action"]["std"] - action.std(0)).max(),
            np.abs(stats["action"]["min"] - action.min(0)).max(), np.abs(stats["action"]["max"] - action.max(0)).max(),
            np.abs(stats["observation.images.top"]["mean"].reshape(3) - top.mean(0)).max()]
    return float(max(gaps))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("data", type=Path, help="the episode files (written by `mgu demos`)")
    p.add_argument("images", type=Path, help="`mgu convert DATA --to lerobot OUT` of DATA")
    p.add_argument("--video", type=Path, help="`mgu convert ... --video` of DATA")
    p.add_argument("--command", default="", help="the command line, for the report")
    p.add_argument("--out", type=Path, required=True, help="the markdown report")
    args = p.parse_args()
    start, src = time.perf_counter(), sources(args.data)
    task_names = json.loads((args.data / "manifest.json").read_text())["task_names"]
    ds = LeRobotDataset(REPO_ID, root=args.images)
    lengths = sum(len(s["action"]) for s in src.values())
    train = range(*map(int, ds.meta.info["splits"]["train"].split(":")))
    ds_train = LeRobotDataset(REPO_ID, root=args.images, episodes=list(train))  # the train split alone
    layout = {"episodes": (ds.num_episodes, len(src)), "frames": (len(ds), lengths),
              "frames of `episodes=` the train split": (len(ds_train),
                                                        sum(len(s["action"]) for s in src.values() if s["split"] == "train"))}
    images = check_frames(ds, src, task_names, exact_images=True)
    chunks, stats_gap = check_chunks(args.images, src), check_stats(ds, src)
    ok = (all(a == b for a, b in layout.values()) and not any(images["mismatches"].values()) and chunks == 0
          and stats_gap < 1e-6)
    names = ("lerobot", "torch", "torchvision", "datasets", "pyarrow", "av") + (("torchcodec",) if args.video else ())
    versions = ", ".join(f"{n} {version(n)}" for n in names)
    lines = ["# LeRobot loads `mgu convert --to lerobot` output\n", f"Command: `{args.command}`\n",
             f"LeRobot environment: Python {sys.version.split()[0]}, {versions} (lerobot installed with "
             "--no-deps beside the torch pair on this machine's disk, then the dependencies its dataset code "
             "imports: the header of scripts/verify_lerobot.sh says why).\n",
             f"Dataset `{args.data}` (made by `{made_by(args.data)}`): {len(src)} episodes, {lengths} frames; "
             f"splits {ds.meta.info['splits']}.\n",
             "## Images as `image` features (the default)\n",
             f"`LeRobotDataset('{REPO_ID}', root='{args.images}')`, with `HF_HUB_OFFLINE=1`:\n",
             "| check | result |", "|---|---|"]
    lines += [f"| {name}: LeRobot / source | {a} / {b} |" for name, (a, b) in layout.items()]
    lines += [f"| {WHAT[k]} that differ from the HDF5 source | {v} |" for k, v in images["mismatches"].items()]
    lines += [f"| frames whose 5-action chunk (`delta_timestamps`, padding) differs | {chunks} of {images['frames']} |",
              f"| largest gap, meta/stats.json vs numpy (action, top image mean) | {stats_gap:.2e} |",
              f"| image mean absolute error (0-255) | {images['image_mae']:.3f} |", "",
              "Tasks as LeRobot reads them (`meta/tasks.parquet`, `item['task']`):\n", "| task_index | task |", "|---|---|"]
    lines += [f"| {i} | {prompt} |" for prompt, i in ds.meta.tasks["task_index"].items()] + [""]
    if args.video:
        dv = LeRobotDataset(REPO_ID, root=args.video)
        vid = check_frames(dv, src, task_names, exact_images=False)
        vid_ok = vid["frames"] == lengths and not any(v for k, v in vid["mismatches"].items() if k != "images")
        ok = ok and vid_ok
        lines += ["## Images as mp4 (`--video`)\n",
                  f"`LeRobotDataset('{REPO_ID}', root='{args.video}')`, decoder `{dv.video_backend}`; "
                  f"codec {dv.meta.features['observation.images.top']['info']['video.codec']}, "
                  f"{dv.meta.features['observation.images.top']['info']['video.pix_fmt']}:\n",
                  "| check | result |", "|---|---|", f"| frames decoded | {vid['frames']} of {lengths} |"]
        lines += [f"| {WHAT[k]} that differ | {v} |" for k, v in vid["mismatches"].items() if k != "images"]
        lines += [f"| image mean absolute error (0-255), mean over frames | {vid['image_mae']:.2f} |",
                  f"| ... worst frame | {vid['image_mae_max']:.2f} |", ""]
    lines.append(f"**{'PASS' if ok else 'FAIL'}** ({time.perf_counter() - start:.0f} s).")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
