"""Training on cached image features: the view encoders' image part frozen and computed once.

From epoch ``frozen_encoder_epoch`` of an MGU-family run on (``MGUConfig.frozen_encoder_epoch``)
the convolutions and the image part of the first FC layer (:meth:`ViewEncoder.features`) stop
learning; their outputs for ``feature_copies`` copies of every frame (copy 0 as recorded, the
others with the run's crop, shift and brightness drawn per sequence, as in training) are computed
once, and each later step feeds one copy per sequence to the rest of the model: the recurrent
part of the encoders, the gate, the GRU and the heads. A step then costs the recurrence alone
(about a tenth of an image step on a CPU), so many more steps fit in the same minutes. One-view
occlusion (a blanked view's features are those of an all-zero frame) and target noise are drawn
per step as before. With ``compile_recurrence`` the recurrence runs through ``torch.compile``
(:func:`compile_recurrence`), about three times faster again.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from dataclasses import dataclass

import torch

from mgu_policy.mgu.encoders import images_to_float
from mgu_policy.policy import Batch
from mgu_policy.training.augment import AugmentParams, augment_batch, occluded_views
from mgu_policy.training.data import EpisodeData, batches

CACHE_STREAM = 7  # the copies' augmentation draws: Generator seeded seed * 1000 + CACHE_STREAM


@dataclass(frozen=True)
class FeatureCache:
    """The frozen image features of a run's data."""

    train: dict[str, torch.Tensor]  # camera -> (K, N, T, F), copy 0 unaugmented
    val: dict[str, torch.Tensor]  # camera -> (1, N_val, T, F), unaugmented
    blank: dict[str, torch.Tensor]  # camera -> (F,), the features of an all-zero frame


RECURRENT_PART = ("fc1_hidden.", "fc2.", "fc3.")  # what of a view encoder reads h_{t-1}: it keeps learning


def freeze_image_encoders(policy) -> None:
    """Stop the image part of every view encoder learning (its gradients are never computed)."""
    for enc in policy.encoders.values():
        for name, p in enc.named_parameters():
            if not name.startswith(RECURRENT_PART):
                p.requires_grad_(False)
                p.grad = None


def compile_recurrence(policy) -> None:
    """Run ``policy.sequence`` (the 60-step recurrence) through ``torch.compile`` from now on.

    On a CPU a cached-feature step is dominated by the thousands of small operations of the
    recurrence and its backward pass; the compiled graph fuses them (about 0.04 s a step instead
    of 0.12 here). The first call of each batch shape compiles (minutes on a 2-core machine, then
    cached on disk by torch). Raises ValueError when no C++ compiler is installed.
    """
    check_compiler()
    policy.sequence = torch.compile(policy.sequence, dynamic=False)


def check_compiler() -> None:
    """Raise ValueError, naming the fix, when no C++ compiler is installed (``compile_recurrence``)."""
    if not any(shutil.which(cc) for cc in ("c++", "g++", "clang++")):
        raise ValueError("compile_recurrence needs a C++ compiler (torch.compile builds its kernels with one): "
                         "install one (e.g. apt install g++) or train without compile_recurrence")


@torch.no_grad()
def _features(policy, data: EpisodeData, copies: int, params: AugmentParams, generator: torch.Generator,
              batch_size: int) -> dict[str, torch.Tensor]:
    plain = AugmentParams()  # copy 0: the frames as recorded
    looks = AugmentParams(crop_max_px=params.crop_max_px, brightness_range=params.brightness_range,
                          shift_max_px=params.shift_max_px)  # no occlusion, no target noise: drawn per step
    out = {cam: [] for cam in policy.cameras}
    for copy in range(copies):
        parts = {cam: [] for cam in policy.cameras}
        for batch in batches(data, batch_size):
            shown = augment_batch(batch, plain if copy == 0 else looks, generator)
            b, t = batch["mask"].shape
            for cam, enc in policy.encoders.items():
                frames = images_to_float(shown["images"][cam]).flatten(0, 1)
                parts[cam].append(enc.features(frames).view(b, t, -1))
        for cam in policy.cameras:
            out[cam].append(torch.cat(parts[cam]))
    return {cam: torch.stack(x) for cam, x in out.items()}


def build_cache(policy, train: EpisodeData, val: EpisodeData, params: AugmentParams, copies: int,
                seed: int, batch_size: int = 20) -> FeatureCache:
    """The cache of a run whose image encoders are frozen; a pure function of the weights and ``seed``."""
    was_training = policy.training
    policy.eval()
    generator = torch.Generator().manual_seed(seed * 1000 + CACHE_STREAM)
    cache = FeatureCache(
        train=_features(policy, train, copies, params, generator, batch_size),
        val=_features(policy, val, 1, params, generator, batch_size),
        blank={cam: enc.features(torch.zeros(1, 3, *policy.config.image_shapes[cam]))[0].detach()
               for cam, enc in policy.encoders.items()})
    policy.train(was_training)
    return cache


def feature_batches(data: EpisodeData, features: dict[str, torch.Tensor], batch_size: int, *,
                    params: AugmentParams | None = None, blank: dict[str, torch.Tensor] | None = None,
                    data_generator: torch.Generator | None = None,
                    augment_generator: torch.Generator | None = None) -> Iterator[Batch]:
    """:func:`mgu_policy.training.data.batches` with ``features`` in place of ``images``.

    With ``augment_generator`` each sequence takes a copy drawn uniformly, one view blanked with
    ``params.occlusion_prob`` (its features replaced by ``blank``'s) and target noise added as in
    :func:`mgu_policy.training.augment.augment_batch`; without it, copy 0 and no augmentation.
    """
    n = len(data)
    order = torch.randperm(n, generator=data_generator) if data_generator is not None else torch.arange(n)
    copies = next(iter(features.values())).shape[0]
    for start in range(0, n, batch_size):
        idx = order[start:start + batch_size]
        batch: Batch = {"task": data.task[idx], "action": data.action[idx], "mask": data.mask[idx]}
        for key in ("layout", "weights"):
            if getattr(data, key) is not None:
                batch[key] = getattr(data, key)[idx]
        if augment_generator is None:
            batch["features"] = {cam: x[0, idx] for cam, x in features.items()}
            yield batch
            continue
        b = len(idx)
        copy = torch.randint(0, copies, (b,), generator=augment_generator)
        hidden = occluded_views(b, len(features), params.occlusion_prob, augment_generator)
        batch["features"] = {}
        for i, (cam, x) in enumerate(features.items()):
            chosen = x[copy, idx].clone()  # (B, T, F)
            chosen[hidden[:, i]] = blank[cam]
            batch["features"][cam] = chosen
        if params.target_noise_std > 0:
            noise = torch.randn(batch["action"].shape, generator=augment_generator)
            batch["action"] = batch["action"] + params.target_noise_std * noise * batch["mask"].unsqueeze(-1)
        yield batch
