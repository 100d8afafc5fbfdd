"""What the rollout runner drives: the `Agent` interface, and the error a failing policy raises."""

from __future__ import annotations

import numpy as np


class Agent:
    """Drives one episode: `begin(env)` after reset, then `act(obs)` and `after_step()` per step.

    `image_scale` is the size of the images it sees, in units of the benchmark's
    (`kitchen_sim.image_scale`): the runner renders its episodes at that size.
    """

    image_scale: float = 1.0

    def begin(self, env) -> None:
        pass

    def act(self, obs: dict) -> np.ndarray:
        raise NotImplementedError

    def after_step(self) -> None:
        pass

    def telemetry(self) -> dict:
        return {}


class PolicyError(RuntimeError):
    """A plug-in policy failed during a rollout (it raised, or returned a bad action): the rollout
    is recorded as an error (`benchmarks.protocol.rollout.run_rollout`) and the evaluation goes on."""
