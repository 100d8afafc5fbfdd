"""How the runtime drives one kind of exported graph: a recurrent step, or chunks of actions.

`mgu_policy.registry` names the stepper of each model kind; the runtime
(:class:`mgu_policy.robot.runtime.PolicyRuntime`) builds it from ``deploy.json`` and a function
that runs the graph on a dict of inputs (raising before any state changes when an output is not
finite). numpy only.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from mgu_policy.robot.ensemble import TemporalEnsembler

RunGraph = Callable[[dict[str, np.ndarray]], list[np.ndarray]]


class RecurrentStepper:
    """One graph call per control step, its state ``h`` fed back (the MGU family)."""

    def __init__(self, deploy: dict[str, Any], run: RunGraph) -> None:
        self.state_size = int(deploy["model"]["state_size"])
        self.run = run
        self.reset()

    def reset(self) -> None:
        self.hidden = np.zeros(self.state_size, np.float32)

    def step(self, feeds: dict[str, np.ndarray], step: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The command of control step `step` and the telemetry (the gate weights)."""
        command, hidden, gates = self.run({**feeds, "h": self.hidden})
        self.hidden = hidden
        return command, {"gate_weights": gates}


class ChunkStepper:
    """A chunk of actions per graph call (ACT): every step's chunks temporally ensembled, or one
    chunk played out before the next is predicted."""

    def __init__(self, deploy: dict[str, Any], run: RunGraph) -> None:
        model = deploy["model"]
        self.chunk_size = int(model["chunk_size"])
        self.temporal_ensemble = bool(model["temporal_ensemble"])
        self.ensembler = TemporalEnsembler(self.chunk_size, float(model["ensemble_decay"]))
        self.std = np.asarray(deploy["action"]["normaliser"]["std"], np.float32)
        self.run = run
        self.reset()

    def reset(self) -> None:
        self.ensembler.reset()
        self.chunk: np.ndarray | None = None

    def step(self, feeds: dict[str, np.ndarray], step: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The command of control step `step` and the telemetry (the ensemble's count and spread)."""
        k = self.chunk_size
        if not self.temporal_ensemble:
            if step % k == 0:
                (self.chunk,) = self.run(feeds)
            return self.chunk[step % k], {}
        (chunk,) = self.run(feeds)
        command = self.ensembler.update(chunk)
        preds = self.ensembler.last_preds / self.std  # normalised, as in torch
        spread = preds.std(0, ddof=1).mean() if len(preds) > 1 else 0.0
        return command, {"ensemble_count": np.array(self.ensembler.last_count),
                         "ensemble_spread": np.array(spread, np.float32)}
