"""Augmentations: seeded, off when configured off, and each does what the paper says."""

import pytest
import torch
import torch.nn.functional as F

from mgu_policy.training.augment import (
    AugmentParams,
    augment_batch,
    occluded_views,
    scale_brightness,
    symmetric_crop,
)

ON = AugmentParams(crop_max_px=2, brightness_range=(0.8, 1.2), occlusion_prob=0.5,
                   target_noise_std=0.05)


def _batch(b=6, t=4):
    g = torch.Generator().manual_seed(0)
    images = {cam: torch.randint(1, 200, (b, t, 16, 20, 3), generator=g, dtype=torch.uint8)
              for cam in ("top", "side", "hand")}
    mask = torch.ones(b, t, dtype=torch.bool)
    mask[0, 2:] = False
    return {"images": images, "task": torch.zeros(b, dtype=torch.int64),
            "action": torch.randn(b, t, 5, generator=g) * mask.unsqueeze(-1), "mask": mask}


def test_same_generator_seed_gives_same_augmentation():
    batch = _batch()
    a = augment_batch(batch, ON, torch.Generator().manual_seed(3))
    b = augment_batch(batch, ON, torch.Generator().manual_seed(3))
    c = augment_batch(batch, ON, torch.Generator().manual_seed(4))
    assert all(torch.equal(a["images"][k], b["images"][k]) for k in a["images"])
    assert torch.equal(a["action"], b["action"])
    assert not torch.equal(a["action"], c["action"])
    assert a["images"]["top"].dtype == torch.uint8


def test_all_off_is_identity():
    batch = _batch()
    out = augment_batch(batch, AugmentParams(), torch.Generator().manual_seed(0))
    assert all(torch.equal(out["images"][k], batch["images"][k]) for k in batch["images"])
    assert torch.equal(out["action"], batch["action"])


def test_crop_trims_both_sides_symmetrically_then_resizes():
    x = torch.randint(0, 256, (5, 3, 16, 20, 3), dtype=torch.uint8)
    trims = torch.randint(0, 3, (5, 2), generator=torch.Generator().manual_seed(1)).tolist()
    out = symmetric_crop(x, 2, torch.Generator().manual_seed(1))
    assert out.dtype == torch.uint8 and out.shape == x.shape
    for i, (kv, kh) in enumerate(trims):
        crop = x[i, :, kv:16 - kv, kh:20 - kh].permute(0, 3, 1, 2).float()
        expected = F.interpolate(crop, size=(16, 20), mode="bilinear", align_corners=False)
        diff = out[i].float() - expected.permute(0, 2, 3, 1)
        assert float(diff.abs().max()) < 1.01  # uint8 kernel: within one grey level
        if not (kv or kh):
            assert torch.equal(out[i], x[i])
    assert any(kv or kh for kv, kh in trims)


def test_scale_brightness_rounds_and_clips():
    x = torch.tensor([0, 10, 100, 250], dtype=torch.uint8).view(1, 1, 1, 4, 1).expand(2, 1, 1,
                                                                                      4, 3)
    out = scale_brightness(x, torch.tensor([0.5, 1.2]))
    assert out[0, 0, 0, :, 0].tolist() == [0, 5, 50, 125]
    assert out[1, 0, 0, :, 0].tolist() == [0, 12, 120, 255]
    with pytest.raises(ValueError, match=r"brightness factors must be in \[0, 2\]"):
        scale_brightness(x, torch.tensor([1.0, 2.5]))


def test_brightness_scales_each_sequence_by_one_factor_in_range():
    batch = _batch()
    batch["images"] = {k: torch.full_like(v, 100) for k, v in batch["images"].items()}
    params = AugmentParams(brightness_range=(0.8, 1.2))
    out = augment_batch(batch, params, torch.Generator().manual_seed(0))["images"]["side"]
    per_seq = out.flatten(1)
    assert torch.equal(per_seq.min(1).values, per_seq.max(1).values)
    assert 80 <= int(out.min()) and int(out.max()) <= 120
    assert int(out.max()) - int(out.min()) > 0


def test_occlusion_blanks_exactly_one_whole_view_of_hit_sequences():
    batch = _batch(b=40)
    out = augment_batch(batch, AugmentParams(occlusion_prob=0.5),
                        torch.Generator().manual_seed(0))["images"]
    blank = torch.stack([(v.flatten(1) == 0).all(1) for v in out.values()], dim=1)  # (B, V)
    assert int(blank.sum(1).max()) == 1
    assert 5 < int(blank.any(1).sum()) < 35
    hits = occluded_views(1000, 3, 0.2, torch.Generator().manual_seed(0))
    assert abs(float(hits.any(1).float().mean()) - 0.2) < 0.05


def test_action_noise_only_on_real_steps():
    batch = _batch()
    out = augment_batch(batch, AugmentParams(target_noise_std=0.1),
                        torch.Generator().manual_seed(0))
    diff = out["action"] - batch["action"]
    assert torch.equal(diff[0, 2:], torch.zeros(2, 5))
    assert 0.05 < float(diff[1:].std()) < 0.2
