"""Rollout and episode videos: the three views tiled and upscaled, with a caption and the outcome.

For MGU-family models each frame also shows the step's gate weights, a heat column of the latent
dimensions and a bar of their mean per camera.
"""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np
from PIL import Image, ImageDraw

from kitchen_sim import constants as C

CAMERA_COLOURS = {"top": (66, 135, 245), "side": (245, 150, 40), "hand": (60, 180, 75)}
SCALE = 4
BANNER = 22


def compose_frame(views: dict[str, np.ndarray], caption: str, gates: np.ndarray | None = None,
                  outcome: bool | None = None) -> np.ndarray:
    """One video frame: views side by side x SCALE, a caption banner, optional gate strips.

    Args:
        views: camera -> uint8 (H, W, 3), in camera order.
        caption: text for the banner (task, step).
        gates: (V, D) gate weights of the step (rows in camera order), or None.
        outcome: when known, colours the banner green (success) or red (failure).
    """
    height = max(v.shape[0] for v in views.values()) * SCALE
    tiles = [np.kron(v, np.ones((SCALE, SCALE, 1), np.uint8)) for v in views.values()]
    tiles = [np.pad(t, ((0, height - t.shape[0]), (0, 4), (0, 0)), constant_values=255) for t in tiles]
    body = np.concatenate(tiles, axis=1)
    if gates is not None:
        body = np.concatenate([body, gate_strip(gates, list(views), height)], axis=1)
    width = body.shape[1]
    banner = Image.new("RGB", (width, BANNER), (30, 30, 30) if outcome is None
                       else ((20, 110, 40) if outcome else (140, 30, 30)))
    ImageDraw.Draw(banner).text((6, 5), caption, fill=(255, 255, 255))
    frame = np.concatenate([np.asarray(banner), body], axis=0)
    pad_h, pad_w = (-frame.shape[0]) % 16, (-frame.shape[1]) % 16  # codec-friendly size
    return np.pad(frame, ((0, pad_h), (0, pad_w), (0, 0)))


def gate_strip(gates: np.ndarray, cameras: list[str], height: int) -> np.ndarray:
    """A (height, 30 V + 8) RGB picture: per camera, its D gate weights as a heat column.

    Beside each column stands a bar of their mean; the camera's initial sits at its foot.

    Args:
        gates: (V, D) gate weights, rows in the order of `cameras`.
        cameras: camera names (they pick the colours).
        height: the picture's height in pixels; each weight gets height // D rows.
    """
    v, dims = gates.shape
    cell = max(1, height // dims)
    panel = Image.new("RGB", (v * 30 + 8, height), (255, 255, 255))
    draw = ImageDraw.Draw(panel)
    for i, cam in enumerate(cameras[:v]):
        colour = np.array(CAMERA_COLOURS.get(cam, (120, 120, 120)))
        x0 = 4 + i * 30
        for d in range(dims):
            w = float(np.clip(gates[i, d], 0, 1))
            c = tuple(int(x) for x in 255 - (255 - colour) * w)
            draw.rectangle([x0, d * cell, x0 + 12, (d + 1) * cell - 1], fill=c)
        mean = float(gates[i].mean())
        draw.rectangle([x0 + 15, height - int(mean * height), x0 + 25, height - 1], fill=tuple(colour))
        draw.text((x0, max(0, height - 12)), cam[0].upper(), fill=(0, 0, 0))
    return np.asarray(panel)


def write_video(frames: list[np.ndarray], out: Path, fps: int = 10) -> Path:
    """Write frames to `out` (.mp4 with H.264, or .gif), atomically; returns `out`.

    Raises:
        ValueError: `out` ends in neither .mp4 nor .gif.
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.tmp{out.suffix}")
    if out.suffix == ".gif":
        imageio.mimsave(tmp, frames, duration=1000 / fps, loop=0)
    elif out.suffix == ".mp4":
        with imageio.get_writer(tmp, fps=fps, codec="libx264", quality=8, macro_block_size=16,
                                ffmpeg_log_level="error") as writer:
            for f in frames:
                writer.append_data(f)
    else:
        raise ValueError(f"video output must end in .mp4 or .gif, got {out.name}")
    tmp.replace(out)
    return out


def episode_video(episode_file: Path, out: Path) -> Path:
    """Video of a recorded demonstration episode file."""
    import h5py

    with h5py.File(episode_file, "r") as f:
        stored = list(f["observations/images"])
        cams = [c for c in C.CAMERAS if c in stored] + [c for c in stored if c not in C.CAMERAS]
        images = {c: f[f"observations/images/{c}"][:] for c in cams}
        task, success = f.attrs["task"], bool(f.attrs["success"])
    frames = []
    for t in range(len(images[cams[0]])):
        caption = f"{task}  step {t + 1}/{len(images[cams[0]])}  expert demo"
        done = success if t == len(images[cams[0]]) - 1 else None
        frames.append(compose_frame({c: images[c][t] for c in cams}, caption, outcome=done))
    return write_video(frames, out)
