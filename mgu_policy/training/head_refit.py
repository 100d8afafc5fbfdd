"""Refit the last layer of a trained MGU policy's current-step head by ridge regression.

The head is ``Linear -> ReLU -> Linear`` on h_t. Its first layer and everything before it stay as
trained; the demonstrations are run through the policy teacher-forced (the recorded frames, latent
means, no augmentation), and the last layer is replaced by the ridge solution from the first
layer's ReLU features to the normalised expert actions of the training episodes. The ridge
strength is the one of ``ALPHAS`` with the lowest action error on the validation episodes; the
trained layer itself takes part in that choice, so a refit never makes the validation error worse.
The policy's architecture, exported graph and runtime are unchanged.
"""

from __future__ import annotations

import torch

from mgu_policy.training.data import EpisodeData, batches

# Ridge strengths relative to the mean feature variance (so a strength means the same on any run).
ALPHAS = (1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0)


@torch.no_grad()
def head_features(policy, data: EpisodeData, batch_size: int = 20) -> tuple[torch.Tensor, torch.Tensor]:
    """The current-step head's hidden features ``(N, K)`` and its targets ``(N, A)`` over the real
    steps of every episode of ``data`` (actions already normalised): the actions, less the
    policy's baseline when it has one (``action_baseline``)."""
    was_training = policy.training
    policy.eval()
    device = policy.action_mean.device
    feats, targets = [], []
    for batch in batches(data, batch_size, device=device):
        _, seq = policy.sequence(batch, sample=False)
        hidden_layer = policy.head_now[1](policy.head_now[0](policy.head_input(seq.hidden)))
        time = torch.arange(batch["mask"].shape[1], device=device).expand(batch["mask"].shape)
        target = batch["action"] - policy.baseline(batch["task"], time, seq.hidden)  # the head's own part
        feats.append(hidden_layer[batch["mask"]].double().cpu())
        targets.append(target[batch["mask"]].double().cpu())
    policy.train(was_training)
    return torch.cat(feats), torch.cat(targets)


def ridge(features: torch.Tensor, targets: torch.Tensor, alpha: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Weights ``(A, K)`` and bias ``(A,)`` minimising ``|f W^T + b - y|^2 + s |W|^2``, the intercept
    free, with ``s = alpha * N * mean feature variance``."""
    mean_f, mean_y = features.mean(0), targets.mean(0)
    f, y = features - mean_f, targets - mean_y
    gram = f.T @ f
    strength = alpha * float(gram.diagonal().mean())
    weight = torch.linalg.solve(gram + strength * torch.eye(gram.shape[0], dtype=gram.dtype), f.T @ y).T
    return weight, mean_y - weight @ mean_f


def _mse(features: torch.Tensor, targets: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> float:
    return float((features @ weight.T + bias - targets).square().mean())


def refit_head(policy, train: EpisodeData, val: EpisodeData, alphas=ALPHAS) -> dict:
    """Replace ``policy.head_now``'s last layer by the ridge fit that does best on ``val``.

    Args:
        policy: a trained MGU-family policy (changed in place).
        train, val: the dataset's splits, actions normalised with the policy's own statistics.
        alphas: the ridge strengths to try.

    Returns:
        ``{"chosen": alpha or "trained", "val_mse": {str(alpha) | "trained": mse},
        "train_mse": {...}, "steps": {"train": N, "val": M}}``, errors in normalised units.

    Raises:
        ValueError: either split has no steps.
    """
    if not bool(train.mask.any()) or not bool(val.mask.any()):
        raise ValueError("refitting the head needs training and validation episodes; the dataset "
                         f"has {len(train)} and {len(val)}")
    f_train, y_train = head_features(policy, train)
    f_val, y_val = head_features(policy, val)
    last = policy.head_now[2]
    trained = (last.weight.detach().double().cpu(), last.bias.detach().double().cpu())
    fits = {"trained": trained} | {str(a): ridge(f_train, y_train, a) for a in alphas}
    val_mse = {name: _mse(f_val, y_val, *fit) for name, fit in fits.items()}
    train_mse = {name: _mse(f_train, y_train, *fit) for name, fit in fits.items()}
    chosen = min(val_mse, key=val_mse.get)
    weight, bias = fits[chosen]
    last.weight.data.copy_(weight.to(last.weight))
    last.bias.data.copy_(bias.to(last.bias))
    return {"chosen": chosen, "val_mse": val_mse, "train_mse": train_mse,
            "steps": {"train": len(f_train), "val": len(f_val)}}
