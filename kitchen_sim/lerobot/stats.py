"""meta/stats.json's statistics, exact: min, max, mean, std, count and quantiles per feature.

Vectors get one value per dimension; images one per channel, shaped (3, 1, 1) and scaled to
[0, 1] as LeRobot normalises them. Image statistics come from each channel's 256-bin histogram,
so they are exact and add up across episodes. Quantiles are the inverted CDF (the smallest
value with at least that share of the samples at or below it), LeRobot's q01 ... q99.
"""

from __future__ import annotations

import numpy as np

QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}


def vector_stats(values: np.ndarray) -> dict[str, list]:
    """Statistics of `values` (N,) or (N, D) over its N samples; a 1-D input gives one-value lists."""
    x = np.asarray(values)
    x2 = x.reshape(len(x), -1)
    out = {"min": x2.min(axis=0).tolist(), "max": x2.max(axis=0).tolist(),
           "mean": x2.mean(axis=0, dtype=np.float64).tolist(), "std": x2.std(axis=0, dtype=np.float64).tolist(),
           "count": [len(x)]}
    for name, q in QUANTILES.items():
        out[name] = np.quantile(x2.astype(np.float64), q, axis=0, method="inverted_cdf").tolist()
    return out


def channel_histogram(frames: np.ndarray) -> np.ndarray:
    """(3, 256) counts of each value of each channel of uint8 `frames` (..., 3)."""
    flat = frames.reshape(-1, frames.shape[-1])
    return np.stack([np.bincount(flat[:, c], minlength=256) for c in range(flat.shape[1])]).astype(np.int64)


def image_stats(histogram: np.ndarray, frames: int) -> dict[str, list]:
    """Per-channel statistics, in [0, 1] and shaped (3, 1, 1), from `channel_histogram` counts.

    Args:
        histogram: (3, 256) counts over all pixels of the frames.
        frames: how many frames they came from (LeRobot's `count`).
    """
    values = np.arange(256, dtype=np.float64) / 255.0
    total = histogram.sum(axis=1, keepdims=True).astype(np.float64)  # (3, 1)
    mean = (histogram * values).sum(axis=1) / total[:, 0]
    var = (histogram * (values - mean[:, None]) ** 2).sum(axis=1) / total[:, 0]
    present = histogram > 0
    below = np.cumsum(histogram, axis=1)  # (3, 256): pixels at or below each value

    def per_channel(v: np.ndarray) -> list:
        return np.asarray(v, dtype=np.float64).reshape(-1, 1, 1).tolist()

    out = {"min": per_channel(values[present.argmax(axis=1)]),
           "max": per_channel(values[255 - present[:, ::-1].argmax(axis=1)]),
           "mean": per_channel(mean), "std": per_channel(np.sqrt(var)), "count": [int(frames)]}
    for name, q in QUANTILES.items():
        rank = np.maximum(1, np.ceil(q * total[:, 0]))  # the rank-th smallest pixel value
        out[name] = per_channel(values[(below >= rank[:, None]).argmax(axis=1)])
    return out
