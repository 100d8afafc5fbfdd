"""`mgu convert --video`: one mp4 per camera, every episode's frames one after another (PyAV).

The encoding is LeRobot's own default (AV1 through SVT-AV1, yuv420p, a key frame every 2
frames, CRF 30): lossy, and at 48 px the 4:2:0 colour subsampling shows, which is why the
lossless `image` features are the default.
"""

from __future__ import annotations

import os
from fractions import Fraction
from pathlib import Path

import numpy as np

CODEC, PIX_FMT, OPTIONS = "libsvtav1", "yuv420p", {"g": "2", "crf": "30"}


def _av():
    try:
        import av
    except ImportError as exc:
        raise ValueError("--video needs PyAV, which is not installed; install the extra with "
                         "`pip install -e '.[lerobot]'`, or convert without --video") from exc
    return av


class CameraVideo:
    """An mp4 being written: frames go in with `add`, in order; `close` finishes the file."""

    def __init__(self, path: Path, fps: int, height: int, width: int):
        av = _av()
        os.environ.setdefault("SVT_LOG", "1")  # SVT-AV1 prints its configuration otherwise (1: errors only)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path, self.frames = path, 0
        self._out = av.open(str(path), "w")
        self._stream = self._out.add_stream(CODEC, rate=Fraction(fps), options=dict(OPTIONS))
        self._stream.pix_fmt, self._stream.height, self._stream.width = PIX_FMT, height, width
        self._frame_type = av.VideoFrame

    def add(self, frames: np.ndarray) -> None:
        """Encode uint8 frames (T, H, W, 3) after those added before."""
        for image in frames:
            for packet in self._stream.encode(self._frame_type.from_ndarray(np.ascontiguousarray(image), format="rgb24")):
                self._out.mux(packet)
            self.frames += 1

    def close(self) -> None:
        for packet in self._stream.encode():  # flush the encoder
            self._out.mux(packet)
        self._out.close()


def video_info(path: Path) -> dict:
    """The `info` of a video feature in info.json, read back from the written file."""
    av = _av()
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        return {"video.height": stream.height, "video.width": stream.width,
                "video.codec": stream.codec_context.codec.canonical_name, "video.pix_fmt": stream.pix_fmt,
                "video.is_depth_map": False, "video.fps": int(stream.base_rate), "video.channels": 3,
                "has_audio": len(container.streams.audio) > 0}


def decode(path: Path) -> np.ndarray:
    """Every frame of an mp4 as uint8 (N, H, W, 3), in order (for checks)."""
    av = _av()
    with av.open(str(path)) as container:
        return np.stack([f.to_ndarray(format="rgb24") for f in container.decode(container.streams.video[0])])
