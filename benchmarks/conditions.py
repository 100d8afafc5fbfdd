"""Observation conditions for robustness tests: blanked views, patches, noise, a physical occluder.

A condition is applied to a `KitchenEnv` before its reset: pixel conditions install
`env.pixel_filter` (what the policy receives), the physical one asks `reset` to put the scene's
occluder panel in front of a camera (what the camera really sees). All randomness comes from the
rollout seed, so every model meets the same occlusions.
"""

from __future__ import annotations

import numpy as np

from kitchen_sim import constants as C

PATCH_FRACTION = 0.5  # side of the square patch, as a fraction of the image height
NOISE_STD = 25.0  # grey levels


def condition_names() -> list[str]:
    names = ["none", "blank_random", "noise"]
    names += [f"blank_{c}" for c in C.CAMERAS]
    names += [f"patch_{c}" for c in C.CAMERAS]
    names += [f"occluder_{c}" for c in ("top", "side")]
    return names


def check_condition(name: str) -> None:
    if name not in condition_names():
        raise ValueError(f"unknown condition {name!r}; valid conditions: {', '.join(condition_names())}")


def apply_condition(env, name: str, seed: int) -> dict:
    """Install condition `name` on `env`; returns the options to pass to `env.reset`."""
    check_condition(name)
    rng = np.random.default_rng([seed, 7])
    env.pixel_filter = None
    if name == "none":
        return {}
    kind, _, cam = name.partition("_")
    if kind == "blank":
        target = C.CAMERAS[rng.integers(len(C.CAMERAS))] if cam == "random" else cam
        env.pixel_filter = lambda views: {c: (np.zeros_like(v) if c == target else v) for c, v in views.items()}
    elif kind == "patch":
        env.pixel_filter = lambda views: {c: (_patch(v) if c == cam else v) for c, v in views.items()}
    elif kind == "noise":
        noise_rng = np.random.default_rng([seed, 11])
        env.pixel_filter = lambda views: {
            c: np.clip(v + noise_rng.normal(0, NOISE_STD, v.shape), 0, 255).astype(np.uint8)
            for c, v in views.items()}
    elif kind == "occluder":
        return {"occluder": cam}
    return {}


def _patch(image: np.ndarray) -> np.ndarray:
    out = image.copy()
    h, w = image.shape[:2]
    s = int(h * PATCH_FRACTION)
    y0, x0 = (h - s) // 2, (w - s) // 2
    out[y0:y0 + s, x0:x0 + s] = 128
    return out
