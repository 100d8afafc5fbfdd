"""ACTPolicy: the modified ACT baseline behind the shared :class:`~mgu_policy.policy.Policy` API.

::

    batch (B, T) ──sample_chunks──► frames at t, a[t:t+k], valid
       a[t:t+k] ──StyleEncoder──► mu, logvar ──► z          (training only; z = 0 otherwise)
       frames, task ──ObservationTokens──► tokens
       z, tokens ──ChunkTransformer──► a_hat[t:t+k] ──► masked L1 + kl_weight * KL
    act(): chunk every step ──TemporalEnsembler──► a_t ──► de-normalise
"""

from __future__ import annotations

import numpy as np
import torch

from mgu_policy.act.chunks import (
    ChunkSamples,
    gather_chunks,
    masked_l1,
    random_steps,
    strided_steps,
)
from mgu_policy.act.config import ACTConfig
from mgu_policy.act.cvae import StyleEncoder, kl_to_standard_normal
from mgu_policy.act.tokens import ObservationTokens
from mgu_policy.act.transformer import ChunkTransformer
from mgu_policy.policy import Batch, Objective, Policy
from mgu_policy.robot.ensemble import TemporalEnsembler

SAMPLES_KEY = "act_samples"  # marks a batch that is already training_view's samples


def _from_frames(frames: Batch) -> ChunkSamples:
    """:meth:`ACTPolicy.training_view`'s one-frame sequences back as chunk samples."""
    images = {cam: x[:, 0] for cam, x in frames["images"].items()}
    return ChunkSamples(images=images, task=frames["task"], action=frames["action"], valid=frames["mask"])


class ACTPolicy(Policy):
    """Action Chunking with Transformers on three images and a task one-hot (no joint state)."""

    def __init__(self, config: ACTConfig) -> None:
        super().__init__()
        self.config = config
        self.tokens = ObservationTokens(config)
        self.style_encoder = StyleEncoder(config)
        self.chunker = ChunkTransformer(config)
        self.register_buffer("action_mean", torch.zeros(config.action_dim))
        self.register_buffer("action_std", torch.ones(config.action_dim))
        self.ensembler = TemporalEnsembler(config.chunk_size, config.ensemble_decay)
        self.reset()

    def predict_chunk(self, images: dict[str, torch.Tensor], task: torch.Tensor,
                      z: torch.Tensor | None = None) -> torch.Tensor:
        """One chunk per sample from its observation.

        Args:
            images: ``{camera: uint8 (N, H, W, 3)}``.
            task: int64 ``(N,)``.
            z: ``(N, latent_dim)`` style latent; zeros (the prior's mean) when omitted.

        Returns:
            ``(N, chunk_size, action_dim)`` normalised actions.
        """
        if z is None:
            z = torch.zeros(task.shape[0], self.config.latent_dim, device=task.device)
        return self.chunker(z, self.tokens(images, task))

    def forward(self, batch: Batch) -> tuple[torch.Tensor, dict[str, float]]:
        """CVAE loss on chunks starting at real steps of every sequence.

        Training mode: ``samples_per_sequence`` random steps per sequence (augmented by the
        training loop, :meth:`training_view`), and z drawn from the style encoder's posterior. Eval mode: the fixed steps 0,
        ``eval_stride``, ... and z = 0 as at test time, so a validation loss is deterministic
        and measures the deployed policy (its ``kl`` term is still the posterior's).
        """
        objective = self.objective(batch)
        return objective.loss, objective.metrics

    def objective(self, batch: Batch) -> Objective:
        """:meth:`forward`, with the sample ``action_sq_err`` ``(N, A)``: the squared error of
        every valid entry of the predicted chunks (normalised units). ``batch`` is sequences, or
        in training the samples :meth:`training_view` drew from them (as the loop passes them,
        augmented); sequences in training mode are sampled here, without augmentation."""
        cfg = self.config
        if batch.get(SAMPLES_KEY):
            s = _from_frames(batch)
        elif self.training:
            s = _from_frames(self.training_view(batch, torch.Generator())[0])
        else:
            seq, start = strided_steps(batch["mask"], cfg.eval_stride)
            s = gather_chunks(batch, seq, start, cfg.chunk_size)
        mu, logvar = self.style_encoder(s.action, s.valid)
        if self.training:
            z = mu + torch.randn_like(mu) * (0.5 * logvar).exp()
        else:
            z = torch.zeros_like(mu)
        pred = self.predict_chunk(s.images, s.task, z)
        l1 = masked_l1(pred, s.action, s.valid)
        kl = kl_to_standard_normal(mu, logvar)
        loss = l1 + cfg.kl_weight * kl
        metrics = {"loss": loss.item(), "l1": l1.item(), "kl": kl.item()}
        sq_err = (pred.detach() - s.action)[s.valid].square()  # (N, A)
        return Objective(loss, metrics, {}, {"action_sq_err": sq_err})

    def training_view(self, batch: Batch, generator: torch.Generator) -> tuple[Batch, torch.Generator]:
        """``samples_per_sequence`` random steps of every sequence, each a one-frame sequence
        (``images`` ``(N, 1, H, W, 3)``, its chunk as ``action`` ``(N, k, A)``, ``mask`` the
        chunk's validity), and the generator to augment them with: ACT's own, seeded from the
        global stream after the steps are drawn (as every ACT run was trained), not the loop's."""
        cfg = self.config
        seq, start = random_steps(batch["mask"], cfg.samples_per_sequence)
        s = gather_chunks(batch, seq, start, cfg.chunk_size)
        own = torch.Generator().manual_seed(int(torch.randint(0, 2**62, ())))
        frames = {"images": {cam: x[:, None] for cam, x in s.images.items()},
                  "task": s.task, "action": s.action, "mask": s.valid, SAMPLES_KEY: True}
        return frames, own

    def reset(self) -> None:
        self.ensembler.reset()
        self._step = 0
        self._chunk: torch.Tensor | None = None
        self._telemetry: dict[str, np.ndarray] = {}

    def _observation(self, images: dict[str, np.ndarray | None]) -> dict[str, torch.Tensor]:
        device = self.action_mean.device
        out = {}
        for cam in self.config.camera_names:
            h, w = self.config.image_shapes[cam]
            img = images.get(cam)
            if img is None:
                img = np.zeros((h, w, 3), np.uint8)
            if img.shape != (h, w, 3) or img.dtype != np.uint8:
                raise ValueError(f"camera {cam!r} needs uint8 ({h}, {w}, 3), got "
                                 f"{img.dtype} {img.shape}")
            out[cam] = torch.from_numpy(np.ascontiguousarray(img)).to(device)[None]
        return out

    @torch.no_grad()
    def act(self, images: dict[str, np.ndarray], task: int) -> np.ndarray:
        """One control step: a new chunk every step, temporally ensembled (or open loop)."""
        was_training = self.training
        self.eval()
        try:
            k = self.config.chunk_size
            if self.config.temporal_ensemble:
                task_t = torch.tensor([task], dtype=torch.long, device=self.action_mean.device)
                chunk = self.predict_chunk(self._observation(images), task_t)[0]  # (k, A)
                action = torch.from_numpy(self.ensembler.update(chunk.cpu().numpy()))
                action = action.to(self.action_mean.device)
                self._telemetry = {
                    "ensemble_count": np.array(self.ensembler.last_count),
                    "ensemble_spread": np.array(self.ensembler.last_spread, np.float32),
                }
            else:
                if self._step % k == 0:
                    task_t = torch.tensor([task], dtype=torch.long,
                                          device=self.action_mean.device)
                    self._chunk = self.predict_chunk(self._observation(images), task_t)[0]
                action = self._chunk[self._step % k]
            self._step += 1
            action = action * self.action_std + self.action_mean
            return action.float().cpu().numpy()
        finally:
            self.train(was_training)

    def telemetry(self) -> dict[str, np.ndarray]:
        """Number of chunk predictions averaged at the last step and their mean spread."""
        return dict(self._telemetry)
