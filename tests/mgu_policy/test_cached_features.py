"""`frozen_encoder_epoch`: training on cached image features after the image encoders freeze."""

from __future__ import annotations

import json

import pytest
import torch

from mgu_policy.training.augment import AugmentParams
from mgu_policy.training.cached_features import build_cache, feature_batches, freeze_image_encoders
from mgu_policy.training.data import batches, load_split
from mgu_policy.training.loop import train
from mgu_policy.variants import build_policy, make_config
from tests.mgu_policy.synthetic import SMALL_ARCH
from tests.mgu_policy.test_aiming import crash_then_resume

FROZEN = {"sample_latents": False, "frozen_encoder_epoch": 2, "feature_copies": 3}


def test_cached_features_give_the_image_pass_its_loss_and_the_blank_view_its_features(tiny_dataset, tiny_meta):
    torch.manual_seed(0)
    policy = build_policy(make_config("proposed", tiny_meta, **SMALL_ARCH, sample_latents=False)).eval()
    train_data, val_data = load_split(tiny_dataset, "train"), load_split(tiny_dataset, "val")
    cache = build_cache(policy, train_data, val_data, AugmentParams(crop_max_px=1, brightness_range=(0.8, 1.2)),
                        copies=3, seed=0, batch_size=4)
    cam = policy.cameras[0]
    assert cache.train[cam].shape[:3] == (3, len(train_data), train_data.mask.shape[1])
    assert not torch.equal(cache.train[cam][0], cache.train[cam][1])  # the copies are augmented
    with torch.no_grad():
        images = next(batches(val_data, 100))
        cached = next(feature_batches(val_data, cache.val, 100))
        assert policy.objective(cached).loss.item() == pytest.approx(policy.objective(images).loss.item(), rel=1e-5)
    again = build_cache(policy, train_data, val_data, AugmentParams(crop_max_px=1, brightness_range=(0.8, 1.2)),
                        copies=3, seed=0, batch_size=4)
    assert all(torch.equal(cache.train[c], again.train[c]) for c in policy.cameras)  # a pure function of seed

    augmented = next(feature_batches(train_data, cache.train, 100, params=AugmentParams(occlusion_prob=1.0),
                                     blank=cache.blank, augment_generator=torch.Generator().manual_seed(0)))
    blanked = [(i, c) for i in range(len(train_data)) for c in policy.cameras
               if torch.equal(augmented["features"][c][i], cache.blank[c].expand_as(augmented["features"][c][i]))]
    assert len(blanked) == len(train_data)  # occlusion 1.0: one view of every sequence


def test_freezing_stops_the_image_part_and_keeps_the_recurrent_part_learning(tiny_meta):
    policy = build_policy(make_config("proposed", tiny_meta, **SMALL_ARCH, encoder="keypoints", num_keypoints=2))
    freeze_image_encoders(policy)
    enc = policy.encoders[policy.cameras[0]]
    frozen = {n for n, p in enc.named_parameters() if not p.requires_grad}
    assert {"conv.0.weight", "fc1_features.weight", "keypoints.scores.weight"} <= frozen
    assert not frozen & {"fc1_hidden.weight", "fc2.weight", "fc3.weight"}


def test_reconstruction_trains_in_the_image_phase_only(tiny_dataset, tmp_path, monkeypatch):
    import mgu_policy.training.loop as loop

    decoder_at_freeze = {}
    real_cache = loop.build_cache

    def noting_the_decoder(policy, *args, **kwargs):
        decoder_at_freeze.update({k: v.clone() for k, v in policy.decoders.state_dict().items()})
        return real_cache(policy, *args, **kwargs)

    monkeypatch.setattr(loop, "build_cache", noting_the_decoder)
    train(tiny_dataset, "mgu_recon", tmp_path / "run", epochs=4, overrides={**SMALL_ARCH, **FROZEN}, progress=False)
    lines = [json.loads(x) for x in (tmp_path / "run/metrics.jsonl").read_text().splitlines()]
    assert [("train_recon" in line, "val_recon" in line) for line in lines] == [(True, True)] * 2 + [(False, False)] * 2
    from safetensors.torch import load_file

    final = load_file(tmp_path / "run/last/model.safetensors")
    assert decoder_at_freeze and all(torch.equal(v, final[f"decoders.{k}"]) for k, v in decoder_at_freeze.items())


def test_a_run_freezes_at_its_epoch_and_resumes_bit_identical(tiny_dataset, tmp_path, monkeypatch):
    overrides = {**SMALL_ARCH, **FROZEN, "occlusion_prob": 0.5, "train_window": 6, "window_warmup": 2}

    def run(out, epochs):
        return train(tiny_dataset, "proposed", out, epochs=epochs, overrides=overrides, progress=False)

    run(tmp_path / "straight", 4)
    crash_then_resume(monkeypatch, lambda: run(tmp_path / "crashed", 4))  # killed in epoch 2, before the freeze
    from safetensors.torch import load_file

    first = load_file(tmp_path / "straight/last/model.safetensors")
    resumed = load_file(tmp_path / "crashed/last/model.safetensors")
    assert all(torch.equal(first[k], resumed[k]) for k in first)
    import mgu_policy.training.loop as loop

    real, calls = loop.feature_batches, {"n": 0}

    def killed_in_the_second_frozen_epoch(*args, **kwargs):
        calls["n"] += 1
        for i, batch in enumerate(real(*args, **kwargs)):
            if calls["n"] == 2 and i == 1:
                raise KeyboardInterrupt
            yield batch

    monkeypatch.setattr(loop, "feature_batches", killed_in_the_second_frozen_epoch)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path / "two", 4)
    monkeypatch.setattr(loop, "feature_batches", real)
    run(tmp_path / "two", 4)  # resumed after the freeze: the cache is built again from the saved weights
    again = load_file(tmp_path / "two/last/model.safetensors")
    assert all(torch.equal(first[k], again[k]) for k in first)
    lines = [json.loads(x) for x in (tmp_path / "straight/metrics.jsonl").read_text().splitlines()]
    assert "grad_norm_encoder_action" in lines[1] and "grad_norm_encoder_action" not in lines[2]
    assert all("val_action" in line for line in lines)
    seen = {}
    real_cache = loop.build_cache

    def noting_the_weights(policy, *args, **kwargs):
        seen.update({k: v.clone() for k, v in policy.state_dict().items()})
        return real_cache(policy, *args, **kwargs)

    monkeypatch.setattr(loop, "build_cache", noting_the_weights)
    run(tmp_path / "three", 4)
    final = load_file(tmp_path / "three/last/model.safetensors")
    assert all(torch.equal(first[k], final[k]) for k in first)
    conv = next(k for k in final if k.endswith("conv.0.weight"))
    assert torch.equal(seen[conv], final[conv])  # frozen from the freeze on
    recurrent = next(k for k in final if k.endswith("fc2.weight"))
    assert not torch.equal(seen[recurrent], final[recurrent])  # still learning


@pytest.mark.parametrize("resets", [False, True], ids=["whole", "hidden_resets"])
def test_the_compiled_recurrence_gives_the_uncompiled_loss_and_gradients(tiny_dataset, tiny_meta, resets):
    from mgu_policy.training.cached_features import compile_recurrence

    torch.manual_seed(0)
    config = make_config("proposed", tiny_meta, **SMALL_ARCH, **FROZEN, compile_recurrence=True)
    eager, compiled = build_policy(config), build_policy(config)
    compiled.load_state_dict(eager.state_dict())
    train_data, val_data = load_split(tiny_dataset, "train"), load_split(tiny_dataset, "val")
    cache = build_cache(eager, train_data, val_data, AugmentParams(), copies=1, seed=0, batch_size=4)
    full = next(feature_batches(train_data, cache.train, 4))
    steps = 6  # the compile time grows with the unrolled steps: a short window keeps the test quick
    batch = {"task": full["task"], "action": full["action"][:, :steps], "mask": full["mask"][:, :steps],
             "features": {cam: x[:, :steps] for cam, x in full["features"].items()}}
    if resets:  # hidden_reset_prob's keep mask goes through the compiled graph as an input
        batch["hidden_keep"] = torch.ones(batch["mask"].shape)
        batch["hidden_keep"][:, 3] = 0.0
    compile_recurrence(compiled)
    losses = []
    for policy in (eager, compiled):
        freeze_image_encoders(policy)
        policy.train()
        loss = policy.objective(batch).loss
        loss.backward()
        losses.append(loss.item())
    assert losses[1] == pytest.approx(losses[0], rel=1e-5)
    for (name, a), b in zip(eager.named_parameters(), compiled.parameters(), strict=True):
        if a.requires_grad:
            torch.testing.assert_close(b.grad, a.grad, rtol=1e-4, atol=1e-6, msg=name)
    with pytest.raises(ValueError, match="frozen_encoder_epoch"):
        make_config("proposed", tiny_meta, compile_recurrence=True)
    with pytest.raises(ValueError, match="sample_latents=false"):
        make_config("proposed", tiny_meta, frozen_encoder_epoch=2, compile_recurrence=True)
    with pytest.raises(ValueError, match="train_window"):
        make_config("proposed", tiny_meta, **FROZEN, compile_recurrence=True, train_window=4)


def test_compile_recurrence_without_a_compiler_names_the_fix(tiny_dataset, tiny_meta, tmp_path, monkeypatch):
    import mgu_policy.training.cached_features as cached

    monkeypatch.setattr(cached.shutil, "which", lambda name: None)
    policy = build_policy(make_config("proposed", tiny_meta, **SMALL_ARCH, **FROZEN, compile_recurrence=True))
    with pytest.raises(ValueError, match="C\\+\\+ compiler.*without compile_recurrence"):
        cached.compile_recurrence(policy)
    with pytest.raises(ValueError, match="C\\+\\+ compiler"):  # at the start of a run, not at the freeze
        train(tiny_dataset, "proposed", tmp_path / "run", epochs=3, progress=False,
              overrides={**SMALL_ARCH, **FROZEN, "compile_recurrence": True})
    assert not (tmp_path / "run").exists()
