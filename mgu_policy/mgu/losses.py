"""The training objective of Eq. (12): action MSE, F-step-ahead MSE, bounded KL alignment."""

from __future__ import annotations

from typing import get_args

import torch

from mgu_policy.mgu.config import KLReading


def gaussian_kl_entries(
    mean_p: torch.Tensor, var_p: torch.Tensor, mean_q: torch.Tensor, var_q: torch.Tensor
) -> torch.Tensor:
    """KL(N(mean_p, var_p) || N(mean_q, var_q)) of each dimension of diagonal Gaussians.

    Closed form per dimension: 0.5 * (log(var_q / var_p) + (var_p + (mean_p - mean_q)^2) / var_q - 1).
    """
    return 0.5 * (
        torch.log(var_q) - torch.log(var_p) + (var_p + (mean_p - mean_q).square()) / var_q - 1.0
    )


def gaussian_kl(
    mean_p: torch.Tensor, var_p: torch.Tensor, mean_q: torch.Tensor, var_q: torch.Tensor
) -> torch.Tensor:
    """KL(N(mean_p, var_p) || N(mean_q, var_q)) of diagonal Gaussians, summed over the last dim."""
    return gaussian_kl_entries(mean_p, var_p, mean_q, var_q).sum(dim=-1)


def kl_entries(
    fused_mean: torch.Tensor,
    fused_var: torch.Tensor,
    view_means: torch.Tensor,
    view_vars: torch.Tensor,
) -> torch.Tensor:
    """KL(fused || view n) per (view, dimension): ``(..., V, D)`` from fused ``(..., D)`` and
    views ``(..., V, D)``."""
    return gaussian_kl_entries(fused_mean.unsqueeze(-2), fused_var.unsqueeze(-2),
                               view_means, view_vars)


def summed_kl(entries: torch.Tensor, per_dim: bool = False) -> torch.Tensor:
    """sum_n KL(fused || view n) ``(...)`` from :func:`kl_entries` ``(..., V, D)``, before any
    bound; with ``per_dim`` each view's KL is divided by D first."""
    per_view = entries.sum(dim=-1)  # (..., V)
    if per_dim:
        per_view = per_view / entries.shape[-1]
    return per_view.sum(dim=-1)


def bounded_kl(
    entries: torch.Tensor, alpha: float, reading: KLReading = "literal", per_dim: bool = False
) -> torch.Tensor:
    """J^KL_t of Eq. (11) under one reading of its clip (see :class:`MGUConfig`).

    With K = :func:`summed_kl`:

    - ``literal``: min(K, alpha); zero gradient above alpha (as ``torch.clamp`` gives).
    - ``keep_direction``: K * min(1, alpha / K), the factor detached: the value of
      ``literal``, the gradient (alpha / K) * dK above alpha and dK below.
    - ``per_entry``: sum of min(entry, alpha / (V * D)) over the (view, dimension) entries
      (each divided by D first when ``per_dim``); at most alpha, reached when all are clipped.
    - ``free_bits``: max(K, alpha); zero gradient below alpha, dK above.

    Args:
        entries: ``(..., V, D)`` from :func:`kl_entries`.
        alpha: the bound.
        reading: one of ``literal``, ``keep_direction``, ``per_entry``, ``free_bits``.
        per_dim: divide each KL by D before the bound (an option, not the paper's KL).

    Returns:
        ``(...)`` the bounded KL per step.
    """
    if reading == "per_entry":
        views, dims = entries.shape[-2:]
        if per_dim:
            entries = entries / dims
        return entries.clamp(max=alpha / (views * dims)).sum(dim=-1).sum(dim=-1)
    total = summed_kl(entries, per_dim)
    if reading == "literal":
        return total.clamp(max=alpha)
    if reading == "keep_direction":
        held = total.detach()
        return total * torch.where(held > alpha, alpha / held, torch.ones_like(held))
    if reading == "free_bits":
        return total.clamp(min=alpha)
    raise ValueError(f"reading must be one of {get_args(KLReading)}, got {reading!r}")


def alignment_kl(
    fused_mean: torch.Tensor,
    fused_var: torch.Tensor,
    view_means: torch.Tensor,
    view_vars: torch.Tensor,
    alpha: float,
    per_dim: bool = False,
    reading: KLReading = "literal",
) -> torch.Tensor:
    """J^KL_t of Eq. (11): sum_n KL(fused || view n) bounded at alpha as ``reading`` says.

    The literal reading, min(sum, alpha), is the paper's: above ``alpha`` the value is
    constant, so its gradient is zero there, which is how the paper keeps the term from
    collapsing the latents early. The others are in :func:`bounded_kl`.

    Args:
        fused_mean: ``(..., D)``; fused_var likewise.
        view_means: ``(..., V, D)``; view_vars likewise.
        alpha: the clipping bound.
        per_dim: divide each KL by D before clipping (an option, not the paper's KL).
        reading: see :func:`bounded_kl`.

    Returns:
        ``(...)`` clipped KL per step.
    """
    entries = kl_entries(fused_mean, fused_var, view_means, view_vars)
    return bounded_kl(entries, alpha, reading, per_dim)


def masked_mean(values: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean of ``values`` ``(B, T)`` over the True entries of ``mask``; 0 when there are none."""
    mask = mask.to(values.dtype)
    return (values * mask).sum() / mask.sum().clamp_min(1.0)


def policy_loss(
    pred_now: torch.Tensor,
    pred_future: torch.Tensor,
    action: torch.Tensor,
    mask: torch.Tensor,
    kl_per_step: torch.Tensor | None,
    *,
    lambda1: float,
    lambda2: float,
    lambda3: float,
    future_offset: int,
    weights: torch.Tensor | None = None,
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Eq. (12), averaged over valid steps of the batch.

    The F-step-ahead term at step t compares ``pred_future[:, t]`` with ``action[:, t + F]``;
    it counts only where both t and t + F are real steps (no wrap-around past the end).

    Args:
        pred_now: ``(B, T, A)`` predicted a_t.
        pred_future: ``(B, T, A)`` predicted a_{t+F}.
        action: ``(B, T, A)`` targets (normalised).
        mask: bool ``(B, T)``, True on real steps.
        kl_per_step: ``(B, T)`` clipped KL, or None to leave the term out.
        lambda1: weight of the action term; lambda2, lambda3 of the others.
        future_offset: F.
        weights: optional ``(B, T, A)`` per-entry weights of the squared errors (the step
            weighting of :func:`mgu_policy.training.weighting.step_weights`); the future term uses those of
            step t + F.

    Returns:
        The total loss and its unweighted terms ``action``, ``future``, ``kl``.
    """
    steps = action.shape[1]
    sq_now = (pred_now - action).square()
    action_mse = (sq_now if weights is None else sq_now * weights).mean(dim=-1)  # (B, T)
    terms = {"action": masked_mean(action_mse, mask)}

    if future_offset < steps:
        both_real = mask[:, :-future_offset] & mask[:, future_offset:]  # (B, T - F)
        future_mse = (pred_future[:, :-future_offset] - action[:, future_offset:]).square()
        if weights is not None:
            future_mse = future_mse * weights[:, future_offset:]
        terms["future"] = masked_mean(future_mse.mean(dim=-1), both_real)
    else:
        terms["future"] = pred_future.sum() * 0.0

    total = lambda1 * terms["action"] + lambda2 * terms["future"]
    if kl_per_step is not None:
        terms["kl"] = masked_mean(kl_per_step, mask)
        total = total + lambda3 * terms["kl"]
    return total, terms


def reconstruction_loss(
    recon: torch.Tensor, target: torch.Tensor, mask: torch.Tensor
) -> torch.Tensor:
    """Per-pixel MSE of one view, averaged over valid steps.

    Args:
        recon: ``(B, T, 3, H, W)`` decoded images in [0, 1].
        target: ``(B, T, 3, H, W)`` input images in [0, 1].
        mask: bool ``(B, T)``.
    """
    return masked_mean((recon - target).square().flatten(2).mean(dim=-1), mask)
