"""The MGU policy: per-view encoders, gated fusion, a GRU and two action heads (Section III)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from mgu_policy.mgu.baseline import lookup
from mgu_policy.mgu.config import MGUConfig
from mgu_policy.mgu.encoders import ViewDecoder, ViewEncoder, images_to_float, view_gaussian
from mgu_policy.mgu.gating import fuse, make_gate, renormalise
from mgu_policy.mgu.layout_terms import layout_readout, layout_terms
from mgu_policy.mgu.losses import (
    bounded_kl,
    kl_entries,
    masked_mean,
    policy_loss,
    reconstruction_loss,
    summed_kl,
)
from mgu_policy.policy import Batch, Objective, Policy


class Step(NamedTuple):
    """What one recurrent step computes (batch-first tensors)."""

    hidden: torch.Tensor  # (B, H) h_t
    view_means: torch.Tensor  # (B, V, D) mu^n_t
    view_vars: torch.Tensor  # (B, V, D) v^n_t
    view_latents: torch.Tensor  # (B, V, D) z^n_t (samples in training, means otherwise)
    weights: torch.Tensor  # (B, V, D) sigma^n_t
    fused_mean: torch.Tensor  # (B, D) mu_t
    fused_var: torch.Tensor  # (B, D) v_t


def _mlp(in_dim: int, hidden: int, out_dim: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(in_dim, hidden), nn.ReLU(), nn.Linear(hidden, out_dim))


def _sample(mean: torch.Tensor, var: torch.Tensor, sample: bool) -> torch.Tensor:
    return mean + var.sqrt() * torch.randn_like(mean) if sample else mean


class ViewWeights(NamedTuple):
    """The recurrent part of every view encoder stacked over views, for batched matmuls."""

    fc1_hidden: torch.Tensor  # (H, V * F0)
    fc2: torch.Tensor  # (V, F0, F1)
    fc2_bias: torch.Tensor  # (V, 1, F1)
    fc3: torch.Tensor  # (V, F1, 2D)
    fc3_bias: torch.Tensor  # (V, 1, 2D)


class MGUPolicy(Policy):
    """Every MGU-family row of Table I; ``config.fusion``, ``use_kl`` and ``recon`` pick it.

    Training (``forward``) samples every latent with the reparameterisation trick; inference
    (``act``, and ``forward`` in eval mode) uses the means.

    ``batched_views`` (True) computes the per-view Gaussians of all views with one batched
    matmul per layer instead of one small matmul per view and layer: the same values (tested
    against the per-view path, the reference), a third of the operations in the 60-step
    recurrence.
    """

    batched_views: bool = True

    def __init__(self, config: MGUConfig) -> None:
        super().__init__()
        self.config = c = config
        self.cameras = c.camera_names
        num_views = len(c.camera_names)
        self.encoders = nn.ModuleDict({
            cam: ViewEncoder(c.image_shapes[cam], c.encoder_channels, c.encoder_fc,
                             c.gru_hidden, c.latent_dim, c.min_variance, c.latent_mean_bound,
                             c.encoder, c.num_keypoints)
            for cam in c.camera_names
        })
        self.gate = make_gate(c.fusion, num_views, c.latent_dim, c.gru_hidden, c.gate_hidden)
        fused_dim = c.latent_dim * (num_views if c.fusion == "concat" else 1)
        self.gru = nn.GRUCell(fused_dim + c.num_tasks, c.gru_hidden)
        head_in = c.gru_hidden + (c.layout_dim if c.layout_to_head else 0)
        self.head_now = _mlp(head_in, c.head_hidden, c.action_dim)
        self.head_future = _mlp(head_in, c.head_hidden, c.action_dim)
        self.decoders = nn.ModuleDict({
            cam: ViewDecoder(c.image_shapes[cam], c.encoder_channels, c.latent_dim)
            for cam in c.camera_names
        }) if c.recon else None
        self.layout_readout = layout_readout(c, num_views)
        if c.action_baseline == "task_step_layout":  # the baseline's own read-out of h_t
            self.baseline_readout = nn.Linear(c.gru_hidden, c.layout_dim)
        self.register_buffer("action_mean", torch.zeros(c.action_dim))
        self.register_buffer("action_std", torch.ones(c.action_dim))
        if c.action_baseline != "none":  # filled by the training loop or a checkpoint, any length
            self.register_buffer("baseline_table", torch.zeros(c.num_tasks, 1, c.action_dim))
        if c.action_baseline == "task_step_layout":
            self.register_buffer("baseline_gain", torch.zeros(c.num_tasks, 1, c.layout_dim, c.action_dim))
        self._hidden: torch.Tensor | None = None
        self._steps = 0
        self._telemetry: dict[str, np.ndarray] = {}

    def step(
        self,
        features: list[torch.Tensor],
        hidden: torch.Tensor,
        task_onehot: torch.Tensor,
        sample: bool,
        present: torch.Tensor | None = None,
        stacked: ViewWeights | None = None,
    ) -> Step:
        """One time step: view Gaussians, gate, fused latent, GRU update (Eqs. 1, 4-10).

        Args:
            features: per view ``(B, F)`` from :meth:`ViewEncoder.features`.
            hidden: ``(B, H)`` h_{t-1}.
            task_onehot: ``(B, num_tasks)``.
            sample: draw z^n_t and z_t (training) or use the means (inference).
            present: optional bool ``(B, V)``; when given, the gate is renormalised over the
                views present.
            stacked: :meth:`stacked_view_weights`, made once per sequence (else per step).
        """
        view_means, view_vars = self.view_distributions(features, hidden, stacked)
        view_latents = _sample(view_means, view_vars, sample)
        weights = self.gate(view_latents, hidden)  # (B, V, D)
        if present is not None:
            weights = renormalise(weights, present)
        fused_mean, fused_var = fuse(weights, view_means, view_vars)
        if self.config.fusion == "concat":
            latent = view_latents.flatten(1)  # (B, V*D)
        else:
            latent = _sample(fused_mean, fused_var, sample)  # (B, D)
        hidden = self.gru(torch.cat([latent, task_onehot], dim=-1), hidden)
        return Step(hidden, view_means, view_vars, view_latents, weights, fused_mean, fused_var)

    def head_input(self, hidden: torch.Tensor) -> torch.Tensor:
        """What the action heads read: h_t, and with ``layout_to_head`` also its layout read-out."""
        if not self.config.layout_to_head:
            return hidden
        return torch.cat([hidden, self.layout_readout(hidden)], dim=-1)

    def set_action_baseline(self, table: torch.Tensor, gain: torch.Tensor | None = None) -> None:
        """Store the (task, step) baseline table ``(num_tasks, T, A)``, any T >= 1 (normalised
        units: :func:`mgu_policy.mgu.baseline.task_step_means`), and with ``task_step_layout`` its
        layout gain ``(num_tasks, T, layout_dim, A)`` (:func:`mgu_policy.mgu.baseline.task_step_layout_fit`)."""
        buffer = getattr(self, "baseline_table", None)
        if buffer is None:
            raise ValueError("this policy has no action baseline (action_baseline='none')")
        c = self.config
        if table.dim() != 3 or table.shape[0] != c.num_tasks or table.shape[2] != c.action_dim or table.shape[1] < 1:
            raise ValueError(f"baseline table must have shape ({c.num_tasks}, T, {c.action_dim}), "
                             f"got {tuple(table.shape)}")
        wants_gain = c.action_baseline == "task_step_layout"
        if wants_gain != (gain is not None):
            raise ValueError(f"action_baseline={c.action_baseline!r} takes "
                             + ("a layout gain beside the table" if wants_gain else "no layout gain"))
        if gain is not None and tuple(gain.shape) != (c.num_tasks, table.shape[1], c.layout_dim, c.action_dim):
            raise ValueError(f"baseline gain must have shape ({c.num_tasks}, {table.shape[1]}, {c.layout_dim}, "
                             f"{c.action_dim}), got {tuple(gain.shape)}")
        self.baseline_table = table.detach().to(buffer).clone()
        if gain is not None:
            self.baseline_gain = gain.detach().to(buffer).clone()

    def fit_buffers(self, state: dict[str, torch.Tensor]) -> None:
        """The baseline table (and gain) take the length of a checkpoint's (its data's longest episode)."""
        for name, dims in (("baseline_table", 3), ("baseline_gain", 4)):
            saved, mine = state.get(name), getattr(self, name, None)
            if saved is not None and mine is not None and saved.dim() == dims:
                setattr(self, name, torch.zeros_like(saved, device=mine.device))

    def baseline(self, task: torch.Tensor, time: torch.Tensor,
                 hidden: torch.Tensor | None = None) -> torch.Tensor | float:
        """The heads' baseline at ``time`` (step index ``(B,)`` or ``(B, S)``), normalised units;
        0 without ``action_baseline``. ``task_step_layout`` needs ``hidden`` (h_t, ``(B, H)`` or
        ``(B, S, H)``) for its layout read-out, which enters detached."""
        c = self.config
        if c.action_baseline == "none":
            return 0.0
        out = lookup(self.baseline_table, task, time)
        if c.action_baseline == "task_step_layout":
            if hidden is None:
                raise ValueError("action_baseline='task_step_layout' needs h_t for its layout read-out")
            layout = self.baseline_readout(hidden).detach().unsqueeze(-2)  # (..., 1, L)
            out = out + (layout @ lookup(self.baseline_gain, task, time)).squeeze(-2)
        return out

    def command(self, hidden: torch.Tensor, task: torch.Tensor | None = None,
                step: torch.Tensor | None = None) -> torch.Tensor:
        """The de-normalised command ``(B, A)`` of the current step's head from h_t ``(B, H)``;
        with ``action_baseline`` the task ``(B,)`` and the episode's step index ``(B,)`` too."""
        out = self.head_now(self.head_input(hidden))
        if self.config.action_baseline != "none":
            if task is None or step is None:
                raise ValueError("a policy with action_baseline needs the task and step index")
            out = out + self.baseline(task, step, hidden)
        return out * self.action_std + self.action_mean

    def stacked_view_weights(self) -> ViewWeights:
        """The encoders' recurrent layers stacked over views (differentiable)."""
        encs = list(self.encoders.values())
        return ViewWeights(
            torch.cat([e.fc1_hidden.weight for e in encs]).t(),
            torch.stack([e.fc2.weight.t() for e in encs]),
            torch.stack([e.fc2.bias for e in encs]).unsqueeze(1),
            torch.stack([e.fc3.weight.t() for e in encs]),
            torch.stack([e.fc3.bias for e in encs]).unsqueeze(1),
        )

    def view_distributions(
        self, features: list[torch.Tensor], hidden: torch.Tensor, stacked: ViewWeights | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Means and variances ``(B, V, D)`` of every view's Gaussian (Eq. 4) at one step."""
        if not self.batched_views:
            dists = [enc.distribution(f, hidden)
                     for enc, f in zip(self.encoders.values(), features, strict=True)]
            return torch.stack([m for m, _ in dists], dim=1), torch.stack([v for _, v in dists], dim=1)
        w = stacked if stacked is not None else self.stacked_view_weights()
        b, v = hidden.shape[0], len(features)
        x = torch.stack(features, dim=0) + (hidden @ w.fc1_hidden).view(b, v, -1).transpose(0, 1)
        x = torch.baddbmm(w.fc2_bias, F.relu(x), w.fc2)  # (V, B, F1)
        out = torch.baddbmm(w.fc3_bias, F.relu(x), w.fc3).transpose(0, 1)  # (B, V, 2D)
        mean, raw = out.contiguous().chunk(2, dim=-1)
        c = self.config  # mean.contiguous(): randn_like keeps strides
        return view_gaussian(mean.contiguous(), raw, c.min_variance, c.latent_mean_bound)

    def forward(self, batch: Batch) -> tuple[torch.Tensor, dict[str, float]]:
        """Loss of Eq. (12) (plus reconstruction when configured) on a batch of sequences."""
        objective = self.objective(batch)
        return objective.loss, objective.metrics

    def encoder_parameters(self) -> list[nn.Parameter]:
        """The view encoders' parameters (convolutions and the three FC layers)."""
        return list(self.encoders.parameters())

    def objective(self, batch: Batch) -> Objective:
        """:meth:`forward`, with the weighted loss terms (``action``, ``future``, ``kl`` when
        ``use_kl``, ``recon`` when ``recon``, ``layout`` when ``layout_weight`` > 0, ``layout_baseline``
        with ``action_baseline='task_step_layout'``) and, over the real steps, the samples
        ``kl_raw`` (the summed KL before the bound, ``(N,)``), ``kl_below_alpha`` (1.0
        where it is below ``kl_clip``), ``view_var`` (every view variance, ``(N * V * D,)``),
        ``view_gap`` (the mean over views of the distance between a view's latent mean and the
        fused mean, ``(N,)``), ``view_gap_relative`` (that over the mean norm of the view
        means) and ``action_sq_err`` (``(N, A)``, normalised units)."""
        c = self.config
        action, mask = batch["action"], batch["mask"]
        frames, seq = self.sequence(batch, sample=self.training and c.sample_latents)
        hiddens = seq.hidden  # (B, T, H)
        entries = kl_entries(seq.fused_mean, seq.fused_var, seq.view_means, seq.view_vars)
        per_dim = c.kl_reduction == "mean"
        kl = bounded_kl(entries, c.kl_clip, c.kl_reading, per_dim)  # (B, T)
        head_input = self.head_input(hiddens)
        pred_now, pred_future = self.head_now(head_input), self.head_future(head_input)
        if c.action_baseline != "none":
            time = batch.get("time")
            if time is None:  # whole episodes from their first step
                time = torch.arange(mask.shape[1], device=mask.device).expand(mask.shape)
            pred_now = pred_now + self.baseline(batch["task"], time, hiddens)
            pred_future = pred_future + self.baseline(batch["task"], time + c.future_offset, hiddens)
        loss, terms = policy_loss(
            pred_now, pred_future, action, mask,
            kl if c.use_kl else None,
            lambda1=c.lambda1, lambda2=c.lambda2, lambda3=c.lambda3, future_offset=c.future_offset,
            weights=batch.get("weights"),
        )
        parts = {"action": c.lambda1 * terms["action"], "future": c.lambda2 * terms["future"]}
        if c.use_kl:
            parts["kl"] = c.lambda3 * terms["kl"]
        terms.setdefault("kl", masked_mean(kl.detach(), mask))
        kl_summed = summed_kl(entries.detach(), per_dim)[mask]  # (N,)
        view_means, fused_mean = seq.view_means.detach()[mask], seq.fused_mean.detach()[mask]
        gap = (view_means - fused_mean.unsqueeze(1)).norm(dim=-1).mean(dim=1)  # (N,)
        samples = {"kl_raw": kl_summed,
                   "kl_below_alpha": (kl_summed < c.kl_clip).to(kl_summed.dtype),
                   "view_var": seq.view_vars.detach()[mask].flatten(),
                   "view_gap": gap,
                   "view_gap_relative": gap / view_means.norm(dim=-1).mean(dim=1).clamp_min(1e-8),
                   "action_sq_err": (pred_now.detach() - action)[mask].square()}
        for name, term in layout_terms(c, self.layout_readout, getattr(self, "baseline_readout", None),
                                       seq, batch).items():
            terms[name] = term
            parts[name] = c.layout_weight * term
            loss = loss + parts[name]
        if self.decoders is not None and frames:  # no frames: cached features, the image phase is over
            every = c.recon_every
            latents = seq.view_latents[:, ::every]  # (B, T', V, D), T' = ceil(T / every)
            recon = sum(
                reconstruction_loss(
                    dec(latents[:, :, i].flatten(0, 1)).view(frames[cam][:, ::every].shape),
                    frames[cam][:, ::every], mask[:, ::every],
                )
                for i, (cam, dec) in enumerate(self.decoders.items())
            )
            terms["recon"] = recon
            parts["recon"] = c.recon_weight * recon
            loss = loss + parts["recon"]
        metrics = {name: float(value.detach()) for name, value in terms.items()}
        metrics["loss"] = float(loss.detach())
        return Objective(loss, metrics, parts, samples)

    def sequence(self, batch: Batch, sample: bool) -> tuple[dict[str, torch.Tensor], Step]:
        """The recurrence over a batch of demonstration sequences (teacher-forced: every step
        sees the recorded frames): the frames as floats ``{camera: (B, T, 3, H, W)}`` and every
        step's :class:`Step`, stacked to ``(B, T, ...)``; latents sampled when ``sample``. With
        ``batch["hidden_keep"]`` (``(B, T)``, training's ``hidden_reset_prob``) h_{t-1} is
        multiplied by it before each step: 0 starts that step afresh."""
        c = self.config
        b, t_len = batch["mask"].shape
        if "features" in batch:  # the image features, computed before (a frozen encoder's)
            frames = {}
            features = [batch["features"][cam] for cam in self.cameras]
        else:
            frames = {cam: images_to_float(batch["images"][cam]) for cam in self.cameras}
            features = [  # per view (B, T, F)
                enc.features(frames[cam].flatten(0, 1)).view(b, t_len, -1)
                for cam, enc in self.encoders.items()
            ]
        task_onehot = F.one_hot(batch["task"], c.num_tasks).to(batch["action"].dtype)
        hidden = batch["action"].new_zeros(b, c.gru_hidden)
        stacked = self.stacked_view_weights() if self.batched_views else None
        keep = batch.get("hidden_keep")  # (B, T): 0 where training forgets h (hidden_reset_prob)
        steps = []
        for t in range(t_len):
            if keep is not None:
                hidden = hidden * keep[:, t, None].to(hidden.dtype)
            steps.append(self.step([f[:, t] for f in features], hidden, task_onehot,
                                   sample, stacked=stacked))
            hidden = steps[-1].hidden
        return frames, Step(*(torch.stack(x, dim=1) for x in zip(*steps, strict=True)))

    def reset(self) -> None:
        """Forget h_t and the telemetry: the next ``act`` starts an episode."""
        self._hidden = None
        self._steps = 0
        self._telemetry = {}

    @torch.inference_mode()
    def act(self, images: dict[str, np.ndarray | None], task: int) -> np.ndarray:
        """One control step from the current frames; updates the hidden state.

        Args:
            images: ``{camera: uint8 (H, W, 3)}``; a missing camera or ``None`` is blanked
                (all-zero frame), and with ``missing_view == "renormalise"`` its gate weight is
                also zeroed.
            task: task index in ``config.task_names`` order.

        Returns:
            float32 ``(A,)`` absolute joint targets (de-normalised).
        """
        c = self.config
        if not 0 <= int(task) < c.num_tasks:
            raise ValueError(f"task must be in [0, {c.num_tasks}), got {task}")
        device = self.action_mean.device
        features, present = [], []
        for cam, enc in self.encoders.items():
            h, w = c.image_shapes[cam]
            frame = images.get(cam)
            present.append(frame is not None)
            if frame is None:
                x = torch.zeros(1, 3, h, w, device=device)
            else:
                if frame.shape != (h, w, 3) or frame.dtype != np.uint8:
                    raise ValueError(f"camera {cam!r} image must be ({h}, {w}, 3) uint8, "
                                     f"got {frame.dtype} {frame.shape}")
                x = images_to_float(torch.from_numpy(np.ascontiguousarray(frame)).to(device))
                x = x.unsqueeze(0)  # (1, 3, H, W)
            features.append(enc.features(x))
        if self._hidden is None:
            self._hidden = torch.zeros(1, c.gru_hidden, device=device)
        onehot = F.one_hot(torch.tensor([int(task)], device=device), c.num_tasks).float()
        mask = None
        if c.missing_view == "renormalise" and not all(present):
            mask = torch.tensor([present], device=device)
        s = self.step(features, self._hidden, onehot, sample=False, present=mask)
        self._hidden = s.hidden
        step = torch.tensor([self._steps], device=device)
        action = self.command(s.hidden, onehot.argmax(dim=-1), step)[0]
        self._steps += 1
        self._telemetry = {
            "gate_weights": s.weights[0],
            "view_latents": s.view_means[0],
            "view_variances": s.view_vars[0],
            "fused_latent": s.fused_mean[0],
            "fused_variance": s.fused_var[0],
            "hidden": s.hidden[0],
        }
        return action.float().cpu().numpy()

    def telemetry(self) -> dict[str, np.ndarray]:
        """The last ``act`` step: ``gate_weights`` (V, D), ``view_latents`` and
        ``view_variances`` (V, D), ``fused_latent`` and ``fused_variance`` (D,), the GRU state
        ``hidden`` (H,) after the step; empty before the first step."""
        return {k: v.float().cpu().numpy() for k, v in self._telemetry.items()}
