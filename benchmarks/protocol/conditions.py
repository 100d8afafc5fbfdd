"""Observation conditions for robustness tests: blanked views, patches, noise, an occluder, visual change.

`with_condition(env, name, seed)` gives the env an agent meets under a condition and the options
of its reset. Pixel conditions are observation wrappers around the `KitchenEnv` (what the policy
receives, and what the wrapper's `render()` shows); the base env is never changed, so an env
reused for the next rollout carries nothing over. The physical condition asks `reset` to stand
the scene's occluder panel in front of a camera (what the camera really sees; the next reset
without it puts the panel away). The visual conditions of `mgu robustness` (`visual_conditions`)
ask `reset` to render the episode with moved cameras, other light or colours, or distractors
(`kitchen_sim.visual`; the physics is untouched). All randomness comes from the rollout seed, so
every model meets the same conditions.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.env import tile_views
from kitchen_sim.protocols import episode_layout
from kitchen_sim.visual import VisualPerturbation, VisualRanges

PATCH_FRACTION = 0.5  # side of the square patch, as a fraction of the image height
NOISE_STD = 25.0  # grey levels
VISUAL_STREAM = 19  # a visual condition of rollout `seed` is drawn from the key [seed, VISUAL_STREAM]


@dataclass(frozen=True)
class VisualCondition:
    """A named visual condition of `mgu robustness`: one factor of `VisualRanges` at full size."""

    name: str
    family: str  # what the plot groups by
    factor: str  # the `VisualRanges` field
    size: float  # in `unit`, for tables and plots
    unit: str
    value: float  # the field's value (its own units)


def _visual_family(family: str, factor: str, unit: str, sizes: tuple, scale: float = 1.0) -> list[VisualCondition]:
    label = {"deg": "deg", "cm": "cm", "%": "pct", "": ""}[unit]
    return [VisualCondition(f"{family}_{size:g}{label}", family, factor, size, unit, size * scale) for size in sizes]


# Every camera turned (about its own random axis) or moved (in a random direction) by exactly the
# size; every light scaled by 1 +- size (tinted and turned in proportion, `VisualRanges.light`);
# every colour group shifted by +-size per RGB channel; a number of distractors on the counter.
# Sizes of one family share their random directions (the key does not depend on the size).
VISUAL_CONDITIONS = {c.name: c for c in [
    *_visual_family("camera_rot", "camera_deg", "deg", (1, 2, 4)),
    *_visual_family("camera_shift", "camera_cm", "cm", (1, 2, 4)),
    *_visual_family("light", "light", "%", (15, 30, 50), 0.01),
    *_visual_family("colours", "colours", "%", (10, 20, 30), 0.01),
    *_visual_family("distractors", "distractors", "", (1, 3, 6)),
]}


def visual_condition_names() -> list[str]:
    """The visual conditions of `mgu robustness` (not in `condition_names()`), family by family."""
    return list(VISUAL_CONDITIONS)


def visual_perturbation(name: str, seed: int, protocol: int = 1) -> VisualPerturbation:
    """What visual condition `name` changes in the rollout of `seed` under `protocol`: a pure
    function of the three. Under protocol 2 the distractors keep clear of the episode's own
    layout (its props can stand anywhere); under protocol 1 of the spawn areas, as always."""
    c = VISUAL_CONDITIONS[name]
    value = int(c.value) if c.factor == "distractors" else c.value
    layout = episode_layout(protocol, seed) if c.factor == "distractors" and protocol != 1 else None
    return VisualRanges(**{c.factor: value}).sample([seed, VISUAL_STREAM], exact=True, layout=layout)


def condition_names() -> list[str]:
    """Every condition `with_condition` knows, "none" first."""
    names = ["none", "blank_random", "noise"]
    names += [f"blank_{c}" for c in C.CAMERAS]
    names += [f"patch_{c}" for c in C.CAMERAS]
    names += [f"occluder_{c}" for c in ("top", "side")]
    return names


def check_condition(name: str) -> None:
    """Raise ValueError, listing the valid names, when `name` is not a condition (nor a visual one)."""
    if name not in condition_names() and name not in VISUAL_CONDITIONS:
        raise ValueError(f"unknown condition {name!r}; valid conditions: {', '.join(condition_names())}; "
                         f"visual conditions: {', '.join(VISUAL_CONDITIONS)}")


def with_condition(env: gym.Env, name: str, seed: int) -> tuple[gym.Env, dict]:
    """The env an agent meets under condition `name` in the rollout of `seed`.

    Args:
        seed: the rollout seed; `blank_random` draws its camera from it, `noise` its noise.

    Returns:
        (`env` itself or a wrapper around it, the options to pass to its `reset`).

    Raises:
        ValueError: `name` is not one of `condition_names()` or `visual_condition_names()`.
    """
    check_condition(name)
    if name in VISUAL_CONDITIONS:
        return env, {"visual": visual_perturbation(name, seed, getattr(env.unwrapped, "protocol", 1))}
    kind, _, cam = name.partition("_")
    if kind == "blank":
        if cam == "random":
            cam = C.CAMERAS[np.random.default_rng([seed, 7]).integers(len(C.CAMERAS))]
        return BlankView(env, cam), {}
    if kind == "patch":
        return PatchView(env, cam), {}
    if kind == "noise":
        return SensorNoise(env, seed), {}
    if kind == "occluder":
        return env, {"occluder": cam}
    return env, {}


class ViewFilter(gym.ObservationWrapper):
    """Changes the camera images of every observation, and `render()` shows the changed ones."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self._pixels: dict[str, np.ndarray] | None = None

    def filter_views(self, views: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The changed views, camera -> uint8 (H, W, 3); `views` itself is left as it is."""
        raise NotImplementedError

    def observation(self, observation: dict) -> dict:
        self._pixels = self.filter_views(observation["pixels"])
        return {**observation, "pixels": self._pixels}

    def render(self):
        """The views of the last observation, tiled as `KitchenEnv.render` tiles them."""
        if self.render_mode != "rgb_array":
            return None
        if self._pixels is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        return tile_views(self._pixels)


def _check_camera(camera: str) -> str:
    if camera not in C.CAMERAS:
        raise ValueError(f"unknown camera {camera!r}; valid cameras: {', '.join(C.CAMERAS)}")
    return camera


class BlankView(ViewFilter):
    """One camera's image replaced by zeros (a dead camera)."""

    def __init__(self, env: gym.Env, camera: str):
        super().__init__(env)
        self.camera = _check_camera(camera)

    def filter_views(self, views):
        return {c: (np.zeros_like(v) if c == self.camera else v) for c, v in views.items()}


class PatchView(ViewFilter):
    """A mid-grey square over the centre of one camera's image (a partial occlusion)."""

    def __init__(self, env: gym.Env, camera: str, fraction: float = PATCH_FRACTION):
        super().__init__(env)
        self.camera = _check_camera(camera)
        self.fraction = fraction

    def filter_views(self, views):
        return {c: (self._patch(v) if c == self.camera else v) for c, v in views.items()}

    def _patch(self, image: np.ndarray) -> np.ndarray:
        out = image.copy()
        h, w = image.shape[:2]
        s = int(h * self.fraction)
        y0, x0 = (h - s) // 2, (w - s) // 2
        out[y0:y0 + s, x0:x0 + s] = 128
        return out


class SensorNoise(ViewFilter):
    """Gaussian noise of `std` grey levels on every image, drawn afresh each step.

    Each reset seeds the generator from the rollout seed (not from the reset's `seed`), so every
    model meets the same noise.
    """

    def __init__(self, env: gym.Env, seed: int, std: float = NOISE_STD):
        super().__init__(env)
        self.rollout_seed = seed
        self.std = std
        self._rng = np.random.default_rng([seed, 11])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._rng = np.random.default_rng([self.rollout_seed, 11])
        return super().reset(seed=seed, options=options)

    def filter_views(self, views):
        return {c: np.clip(v + self._rng.normal(0, self.std, v.shape), 0, 255).astype(np.uint8)
                for c, v in views.items()}
