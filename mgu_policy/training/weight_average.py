"""An exponential moving average of a policy's weights (``ema_decay``): what it is validated, scored and saved with."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from typing import Any

import torch

from mgu_policy.policy import Policy


class WeightAverage:
    """The running average ``a <- d a + (1 - d) w`` of every floating-point entry of a policy's
    state, updated after each optimiser step, with ``d = min(decay, (1 + n) / (10 + n))`` at the
    n-th update so that the first steps' random weights fade quickly (the usual warm-up).

    Training steps on the live weights; :meth:`applied` swaps the average in for validation,
    closed-loop checks and the saved checkpoints, and the live weights back afterwards.
    """

    def __init__(self, policy: Policy, decay: float) -> None:
        if not 0.0 < decay < 1.0:
            raise ValueError(f"ema_decay must be in (0, 1) for a weight average, got {decay}")
        self.decay = decay
        self.updates = 0
        self.average = {name: t.detach().clone() for name, t in policy.state_dict().items() if t.is_floating_point()}

    @torch.no_grad()
    def update(self, policy: Policy) -> None:
        """One step of the average towards the policy's current weights."""
        self.updates += 1
        weight = 1.0 - min(self.decay, (1 + self.updates) / (10 + self.updates))
        state = policy.state_dict()
        for name, mean in self.average.items():
            mean.lerp_(state[name], weight)

    @torch.no_grad()
    def adopt_frozen(self, policy: Policy) -> None:
        """Set the average of every parameter that no longer learns to its live value: a frozen
        encoder's cached features were computed with the live weights, so the average must use them."""
        for name, p in policy.named_parameters():
            if not p.requires_grad and name in self.average:
                self.average[name].copy_(p)

    @contextmanager
    def applied(self, policy: Policy) -> Iterator[None]:
        """Run the block with the average in the policy's weights (in place), then put the live ones back."""
        state = policy.state_dict()
        live = {name: state[name].detach().clone() for name in self.average}
        with torch.no_grad():
            for name, mean in self.average.items():
                state[name].copy_(mean)
        try:
            yield
        finally:
            with torch.no_grad():
                for name, value in live.items():
                    state[name].copy_(value)

    def state_dict(self) -> dict[str, Any]:
        return {"updates": self.updates, "average": self.average}

    def load_state_dict(self, saved: dict[str, Any]) -> None:
        """Restore a saved average (:meth:`state_dict`).

        Raises:
            ValueError: it does not hold the policy's entries.
        """
        if set(saved["average"]) != set(self.average):
            raise ValueError("the saved weight average does not match the model; delete the run's "
                             "training_state folder to start over")
        self.updates = int(saved["updates"])
        for name, value in saved["average"].items():
            self.average[name].copy_(value)


def averaged(average: WeightAverage | None, policy: Policy):
    """``average.applied(policy)``, or a no-op without an average."""
    return nullcontext() if average is None else average.applied(policy)
