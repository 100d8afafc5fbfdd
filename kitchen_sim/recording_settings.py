"""How a dataset's demonstrations were recorded: one named, checked record instead of a tuple of five floats."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

from kitchen_sim.grasp_miss import MAX_MISS_RATE
from kitchen_sim.image_scale import camera_shapes
from kitchen_sim.layout import MAX_LAYOUT_SPREAD
from kitchen_sim.protocols import DEFAULT_PROTOCOL, check_protocol

MAX_NOISE_STD = 0.2  # rad: beyond it a demonstration shows noise more than it shows the task
MAX_NOISE_CORR_STEPS = 60.0  # control steps: an episode's length; beyond it the noise is one offset

# field -> the episode-file attribute and manifest key that store it (absent: the default)
STORED_AS = {"noise_std": "action_noise_std", "noise_corr_steps": "action_noise_corr_steps",
             "layout_spread": "layout_spread", "image_scale": "image_scale", "grasp_miss_rate": "grasp_miss_rate",
             "protocol": "protocol"}


@dataclass(frozen=True)
class RecordingSettings:
    """The six settings of `mgu demos` that make a dataset what it is; one of each per dataset.

    Every value is checked here, once, when the record is made (a ValueError names the rule):

    - ``noise_std``: recovery demonstrations' noise on the executed arm targets, rad, 0 to 0.2;
    - ``noise_corr_steps``: its AR(1) correlation time in control steps, 0 (white) to 60, only
      with noise;
    - ``layout_spread``: the objects' position range in units of the benchmark's, 0 to 2;
    - ``image_scale``: the images' size in units of the benchmark's (`kitchen_sim.image_scale`);
    - ``grasp_miss_rate``: the share of episodes whose first grasp is pushed off, 0 to 1;
    - ``protocol``: which starting layouts (`kitchen_sim.protocols`), 1 or 2.
    """

    noise_std: float = 0.0
    noise_corr_steps: float = 0.0
    layout_spread: float = 1.0
    image_scale: float = 1.0
    grasp_miss_rate: float = 0.0
    protocol: int = DEFAULT_PROTOCOL

    def __post_init__(self) -> None:
        object.__setattr__(self, "protocol", check_protocol(self.protocol))
        if self.protocol != 1 and self.layout_spread != 1.0:
            raise ValueError("--layout-spread applies to protocol 1's layouts only; protocol 2's are already wide")
        for f in fields(self):  # numbers as floats, -0.0 as 0.0
            if f.name == "protocol":
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{f.name} must be a finite number, got {value!r}")
            object.__setattr__(self, f.name, float(value) + 0.0)
        if not 0 <= self.noise_std <= MAX_NOISE_STD:
            raise ValueError(f"noise must be in [0, {MAX_NOISE_STD}] rad, got {self.noise_std}")
        if not 0 <= self.noise_corr_steps <= MAX_NOISE_CORR_STEPS:
            raise ValueError(f"noise correlation must be in [0, {MAX_NOISE_CORR_STEPS}] control steps, "
                             f"got {self.noise_corr_steps}")
        if self.noise_corr_steps > 0 and self.noise_std == 0:
            raise ValueError("a noise correlation needs noise: give --noise STD as well")
        if not 0 <= self.layout_spread <= MAX_LAYOUT_SPREAD:
            raise ValueError(f"layout spread must be in [0, {MAX_LAYOUT_SPREAD:g}], got {self.layout_spread}")
        camera_shapes(self.image_scale)  # raises naming the allowed scales
        if not 0 <= self.grasp_miss_rate <= MAX_MISS_RATE:
            raise ValueError(f"grasp miss rate must be in [0, {MAX_MISS_RATE:g}], got {self.grasp_miss_rate}")

    @classmethod
    def stored(cls, values: Mapping) -> RecordingSettings:
        """The settings an episode file's attributes or a manifest record (absent keys: defaults).
        Stored values are not range-checked again beyond being numbers: they are what was recorded."""
        out = cls.__new__(cls)
        for f in fields(cls):
            value = values.get(STORED_AS[f.name], f.default)
            object.__setattr__(out, f.name, int(value) if f.name == "protocol" else float(value) + 0.0)
        return out

    def versus(self, other: RecordingSettings) -> str:
        """"A, not B" in words, naming both protocols where they differ (protocol 1 says nothing in a label)."""
        text = f"{self.label()}, not {other.label()}"
        if self.protocol != other.protocol:
            text += f" (protocol {self.protocol} episodes, not protocol {other.protocol})"
        return text

    def label(self) -> str:
        """As words: "noise 0.02 rad", "noise 0.03 rad AR(1) over 8 steps", "noise 0.0 rad, layout
        spread 1.6", "noise 0.0 rad, image scale 2", "noise 0.0 rad, grasp miss rate 0.3"."""
        return (f"noise {self.noise_std} rad" + (f" AR(1) over {self.noise_corr_steps:g} steps"
                                                 if self.noise_corr_steps > 0 else "")
                + (f", layout spread {self.layout_spread:g}" if self.layout_spread != 1.0 else "")
                + (f", image scale {self.image_scale:g}" if self.image_scale != 1.0 else "")
                + (f", grasp miss rate {self.grasp_miss_rate:g}" if self.grasp_miss_rate > 0 else "")
                + (f", protocol {self.protocol}" if self.protocol != 1 else ""))
