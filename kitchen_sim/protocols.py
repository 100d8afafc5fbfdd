"""The benchmark's protocols: which starting layouts an episode is drawn from.

Protocol 1 is the paper's setting (`kitchen_sim.layout`: one shared layout, every object within
2.5 cm of its spot) and stays exactly as it is, so every result made under it reproduces. Protocol 2
(`kitchen_sim.layout_protocol2`) draws layouts that a blind policy cannot guess. Seeds are the same
in both (`kitchen_sim.seeds`); docs/benchmark_protocol.md has a section per protocol.
"""

from __future__ import annotations

import numpy as np

from kitchen_sim.layout import Layout, sample_layout
from kitchen_sim.layout_protocol2 import sample_layout_protocol2

PROTOCOLS = (1, 2)
DEFAULT_PROTOCOL = 1


def check_protocol(protocol) -> int:
    """`protocol` as an int, or a ValueError naming the valid ones."""
    if isinstance(protocol, bool) or protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; valid: {', '.join(map(str, PROTOCOLS))} "
                         "(1: the paper's layouts, 2: layouts a blind policy cannot guess)")
    return int(protocol)


def draw_layout(protocol: int, rng: np.random.Generator, spread: float = 1.0) -> Layout:
    """An episode's starting layout under `protocol`; `spread` (recording wider layouts) is
    protocol 1's option only."""
    if check_protocol(protocol) == 1:
        return sample_layout(rng, spread)
    if spread != 1.0:
        raise ValueError("layout_spread applies to protocol 1's layouts only; protocol 2's are already wide")
    return sample_layout_protocol2(rng)


def episode_layout(protocol: int, seed: int) -> Layout:
    """The starting layout that `KitchenEnv(protocol=protocol).reset(seed=seed)` draws."""
    from gymnasium.utils import seeding

    return draw_layout(protocol, seeding.np_random(seed)[0])
