"""How far each visual factor may vary, and the draw of one `VisualPerturbation` from a seed key.

Each factor draws from a generator of its own, `default_rng([*key, stream])`, so turning one
factor on or off never changes what another draws, and the same key gives the same draw.
With `exact=True` each factor takes its full size (the robustness suite: a camera turned by
exactly D degrees); otherwise a size up to it (domain randomisation of a dataset).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.layout import Layout
from kitchen_sim.visual.distractors import MAX_DISTRACTORS, place_distractors
from kitchen_sim.visual.perturbation import COLOUR_GROUPS, CameraOffset, LightChange, VisualPerturbation
from kitchen_sim.visual.props import prop_offsets

LIMITS = {"camera_deg": 20.0, "camera_cm": 10.0, "light": 0.9, "colours": 1.0, "distractors": MAX_DISTRACTORS,
          "props_cm": 5.0}
LIGHT_TILT_DEG = 60.0  # per unit of `light`: the ceiling light turns by up to light x 60 degrees
LIGHT_TINT = 0.2  # per unit of `light`: each colour channel of the lights scaled by up to 1 +- light x 0.2
STREAMS = {"camera_deg": 1, "camera_cm": 2, "light": 3, "colours": 4, "distractors": 5, "props_cm": 6}


@dataclass(frozen=True)
class VisualRanges:
    """The size of each randomisation factor; every factor is off (0) by default.

    Attributes:
        camera_deg: each camera turned about a random axis through its lens by up to this (degrees).
        camera_cm: each camera moved in a random direction by up to this (cm).
        light: every light's intensity scaled by a factor in [1 - light, 1 + light], its colour
            tinted by up to light x LIGHT_TINT per channel, the ceiling light turned by up to
            light x LIGHT_TILT_DEG degrees.
        colours: each colour group (counter, sink, each prop) shifted by up to this per RGB channel
            (colours are in [0, 1]).
        distractors: this many visual-only objects on the counter.
        props_cm: the props the episode's task never touches nor aims at drawn moved by up to
            this per coordinate (cm), each with what rests on it (`kitchen_sim.visual.props`).
    """

    camera_deg: float = 0.0
    camera_cm: float = 0.0
    light: float = 0.0
    colours: float = 0.0
    distractors: int = 0
    props_cm: float = 0.0

    def __post_init__(self):
        for name, limit in LIMITS.items():
            value = getattr(self, name)
            if not 0 <= value <= limit:  # also refuses nan
                raise ValueError(f"{name} must be from 0 to {limit}, got {value}")
        if self.distractors != int(self.distractors):
            raise ValueError(f"distractors must be a whole number, got {self.distractors}")

    @property
    def off(self) -> bool:
        """Whether every factor is off (a draw then changes nothing)."""
        return all(v == 0 for v in asdict(self).values())

    def to_json(self) -> dict:
        """Plain JSON; `props_cm` only when on, so that every record written before it existed reads the same."""
        return {k: (int(v) if k == "distractors" else float(v)) for k, v in asdict(self).items()
                if k != "props_cm" or v}

    def sample(self, key: Sequence[int], exact: bool = False, layout: Layout | None = None,
               task: str | None = None) -> VisualPerturbation:
        """The perturbation of seed key `key` (e.g. `[seed, copy]`): a pure function of its arguments.

        Args:
            exact: every factor at its full size (in a random direction or sign) instead of a
                size drawn up to it.
            layout: the episode's layout, which the distractors keep clear of (protocol 2); None:
                they keep clear of protocol 1's spawn areas, as every protocol 1 result was drawn.
            task: the episode's task, whose free props `props_cm` moves (needed when it is on).

        Raises:
            ValueError: `props_cm` is on and no `task` is given.
        """
        if self.props_cm and task is None:
            raise ValueError("props_cm moves the props the episode's task never touches: pass the task")
        rng = {name: np.random.default_rng([*key, stream]) for name, stream in STREAMS.items()}
        cameras = {}
        if self.camera_deg or self.camera_cm:
            turn, move = rng["camera_deg"], rng["camera_cm"]
            for cam in C.CAMERAS:
                angle = math.radians(_size(turn, self.camera_deg, exact))
                rotation = _direction(turn) * angle if self.camera_deg else np.zeros(3)
                shift = _direction(move) * _size(move, self.camera_cm, exact) / 100 if self.camera_cm else np.zeros(3)
                cameras[cam] = CameraOffset(tuple(rotation.tolist()), tuple(shift.tolist()))
        light = LightChange()
        if self.light:
            r = rng["light"]
            tilt_axis = np.array([*_direction(r)[:2], 0.0])
            tilt_axis /= max(np.linalg.norm(tilt_axis), 1e-12)
            tilt = tilt_axis * math.radians(_size(r, self.light * LIGHT_TILT_DEG, exact))
            light = LightChange(1.0 + _signed(r, self.light, exact), tuple(tilt.tolist()),
                                tuple(1.0 + _signed(r, self.light * LIGHT_TINT, exact) for _ in range(3)))
        colours = {}
        if self.colours:
            r = rng["colours"]
            colours = {g: tuple(_signed(r, self.colours, exact) for _ in range(3)) for g in COLOUR_GROUPS}
        distractors = place_distractors(rng["distractors"], int(self.distractors), layout) if self.distractors else ()
        props = prop_offsets(rng["props_cm"], task, self.props_cm, exact) if self.props_cm else {}
        return VisualPerturbation(cameras, light, colours, distractors, props)


def _direction(rng: np.random.Generator) -> np.ndarray:
    """A unit vector, uniform on the sphere."""
    v = rng.normal(size=3)
    return v / max(np.linalg.norm(v), 1e-12)


def _size(rng: np.random.Generator, limit: float, exact: bool) -> float:
    """`limit`, or a size drawn uniformly in [0, limit] (one number is drawn either way)."""
    u = float(rng.uniform())
    return limit if exact else limit * u


def _signed(rng: np.random.Generator, limit: float, exact: bool) -> float:
    """+-`limit` (a random sign), or a value drawn uniformly in [-limit, limit]."""
    u = float(rng.uniform(-1.0, 1.0))
    return math.copysign(limit, u) if exact else limit * u
