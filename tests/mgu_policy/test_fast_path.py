"""The training fast path computes what the plain path computes: batched view encoders, chunked
convolutions, the crop grouped by trim, and the fused AdamW step."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from mgu_policy.mgu import encoders
from mgu_policy.training.augment import symmetric_crop
from mgu_policy.training.loop import make_optimizer
from mgu_policy.variants import build_policy, make_config
from tests.mgu_policy.synthetic import REAL_SHAPES

MGU_ROWS = ["proposed", "concat_kl", "uniform_kl", "mgu_kl_recon", "mgu_only"]


def _batch(b: int = 3, t: int = 10, seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    return {"images": {c: torch.randint(0, 256, (b, t, h, w, 3), dtype=torch.uint8, generator=g)
                       for c, (h, w) in REAL_SHAPES.items()},
            "task": torch.randint(0, 5, (b,), generator=g), "action": torch.randn(b, t, 5, generator=g),
            "mask": torch.ones(b, t, dtype=torch.bool)}


def _loss_and_grads(policy, batch, seed: int = 1):
    policy.zero_grad()
    torch.manual_seed(seed)  # the same latent samples on both paths
    loss, _ = policy(batch)
    loss.backward()
    return loss.detach(), [p.grad.clone() for p in policy.parameters()]


@pytest.mark.parametrize("variant", MGU_ROWS)
def test_batched_view_encoders_give_the_per_view_loss_and_gradients(variant, monkeypatch):
    policy = build_policy(make_config(variant))
    policy.train()
    batch = _batch()
    policy.batched_views = True
    monkeypatch.setattr(encoders, "CONV_CHUNK", 7)  # several chunks, a ragged last one
    fast_loss, fast_grads = _loss_and_grads(policy, batch)
    policy.batched_views = False
    monkeypatch.setattr(encoders, "CONV_CHUNK", 10_000)  # one convolution call per view
    plain_loss, plain_grads = _loss_and_grads(policy, batch)
    torch.testing.assert_close(fast_loss, plain_loss, rtol=1e-5, atol=1e-5)
    for fast, plain in zip(fast_grads, plain_grads, strict=True):
        torch.testing.assert_close(fast, plain, rtol=1e-5, atol=1e-5 * float(plain.abs().max()) + 1e-8)


def test_the_grouped_crop_equals_one_resize_per_sequence():
    images = torch.randint(0, 256, (9, 4, 48, 64, 3), dtype=torch.uint8)
    trims = torch.randint(0, 4, (9, 2), generator=torch.Generator().manual_seed(5)).tolist()
    expected = images.clone()
    for i, (kv, kh) in enumerate(trims):
        if kv or kh:
            crop = images[i, :, kv:48 - kv, kh:64 - kh].contiguous().permute(0, 3, 1, 2)
            expected[i] = F.interpolate(crop, size=(48, 64), mode="bilinear", align_corners=False).permute(0, 2, 3, 1)
    got = symmetric_crop(images, 3, torch.Generator().manual_seed(5))
    assert torch.equal(got, expected)


def test_the_fused_adamw_step_matches_the_plain_one():
    config = make_config("proposed")
    policy = build_policy(config)
    _, grads = _loss_and_grads(policy, _batch(b=2, t=6))
    start = [p.detach().clone() for p in policy.parameters()]
    results = []
    for fused in (True, False):
        with torch.no_grad():
            for p, s, g in zip(policy.parameters(), start, grads, strict=True):
                p.copy_(s)
                p.grad = g.clone()
        opt = make_optimizer(policy, config) if fused else torch.optim.AdamW(
            policy.parameters(), lr=config.lr, weight_decay=config.weight_decay)
        for _ in range(3):
            opt.step()
        results.append([p.detach().clone() for p in policy.parameters()])
    assert make_optimizer(policy, config).defaults.get("fused"), "the fused kernel is used on CPU"
    for a, b in zip(*results, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)
