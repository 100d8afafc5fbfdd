"""The aiming study's options (issue #34): encoders, deterministic latents, the layout read-out,
random shift; each exports with parity and trains with an exact resume."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

import mgu_policy.training.loop as train_module
from mgu_policy import checkpoint
from mgu_policy.export import writer as export_module
from mgu_policy.mgu.encoders import ViewEncoder
from mgu_policy.spatial import KeypointHead, add_coordinate_channels, pixel_grid, spatial_soft_argmax
from mgu_policy.training.augment import random_shift
from mgu_policy.training.loop import train
from mgu_policy.variants import build_policy, make_config
from tests.mgu_policy.synthetic import SMALL_ARCH, random_batch
from tests.mgu_policy.test_runtime import TOL, rollout_parity

ENCODERS = ["paper", "coords", "keypoints"]


@pytest.mark.parametrize("encoder", ENCODERS)
@pytest.mark.parametrize("shape", [(48, 48), (48, 64)])
def test_encoder_shapes_and_gradient_reaches_the_first_layer(encoder, shape):
    torch.manual_seed(0)
    enc = ViewEncoder(shape, (8, 16, 32), (128, 64), 64, 16, 1e-4, encoder=encoder, num_keypoints=16)
    images = torch.rand(5, 3, *shape, requires_grad=False)
    features = enc.features(images)
    assert features.shape == (5, 128)
    mean, var = enc.distribution(features, torch.zeros(5, 64))
    assert mean.shape == var.shape == (5, 16)
    (mean.square().sum() + var.sum()).backward()
    first = enc.conv[0].weight.grad
    assert first is not None and first.abs().sum() > 0
    assert enc.conv[0].weight.shape[1] == (3 if encoder == "paper" else 5)
    if encoder == "keypoints":
        assert enc.keypoints.scores.weight.grad.abs().sum() > 0
        assert enc.keypoints.log_temperature.grad.abs().sum() > 0


def test_the_paper_encoder_is_unchanged_by_the_option():
    """`encoder="paper"` builds exactly the parameters (names, shapes, values) of before."""
    torch.manual_seed(3)
    default = build_policy(make_config("proposed"))
    torch.manual_seed(3)
    explicit = build_policy(make_config("proposed", encoder="paper"))
    a, b = default.state_dict(), explicit.state_dict()
    assert a.keys() == b.keys()
    assert not any("keypoints" in k or "layout" in k for k in a)
    assert all(torch.equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("shape", [(24, 24), (24, 32)])
def test_soft_argmax_of_a_one_hot_map_is_that_pixels_coordinates(shape):
    h, w = shape
    xs, ys = pixel_grid(h, w)
    maps = torch.zeros(2, 3, h, w)
    spots = [(0, 0), (h - 1, w - 1), (7, 11)]
    for k, (r, c) in enumerate(spots):
        maps[:, k, r, c] = 1.0
    points = spatial_soft_argmax(maps * 1e4)  # a one-hot peak: all the mass on one pixel
    for k, (r, c) in enumerate(spots):
        assert points[0, 2 * k].item() == pytest.approx(xs[r, c].item(), abs=1e-6)
        assert points[0, 2 * k + 1].item() == pytest.approx(ys[r, c].item(), abs=1e-6)
    assert xs[0, 0].item() == pytest.approx(-1 + 1 / w) and ys[-1, 0].item() == pytest.approx(1 - 1 / h)


def test_soft_argmax_of_a_flat_map_is_the_centre_and_keypoint_head_shapes():
    assert torch.allclose(spatial_soft_argmax(torch.zeros(1, 2, 6, 8)), torch.zeros(1, 4), atol=1e-6)
    head = KeypointHead(8, 5)
    assert head(torch.rand(3, 8, 24, 32)).shape == (3, 10)
    coords = add_coordinate_channels(torch.zeros(2, 3, 4, 6))
    assert coords.shape == (2, 5, 4, 6)
    assert torch.equal(coords[0, 3], pixel_grid(4, 6)[0]) and torch.equal(coords[1, 4], pixel_grid(4, 6)[1])


@pytest.mark.parametrize("sample", [True, False])
def test_deterministic_latents_make_training_passes_repeatable(sample):
    torch.manual_seed(0)
    policy = build_policy(make_config("proposed", sample_latents=sample)).train()
    batch = random_batch(layout=False)
    first, second = policy.objective(batch).loss, policy.objective(batch).loss
    assert torch.equal(first, second) is (not sample)


@pytest.mark.parametrize("stage", ["hidden", "fused", "views", "views_shared"])
def test_layout_read_out_adds_a_weighted_term_at_its_stage(stage):
    torch.manual_seed(0)
    policy = build_policy(make_config("proposed", layout_weight=100.0, layout_stage=stage)).train()
    objective = policy.objective(random_batch())
    assert objective.metrics["layout"] > 0
    assert objective.parts["layout"].item() == pytest.approx(100.0 * objective.metrics["layout"], rel=1e-5)
    objective.loss.backward()
    readout = policy.layout_readout if stage != "views" else policy.layout_readout[0]
    assert readout.weight.grad.abs().sum() > 0
    with pytest.raises(ValueError, match="layout targets"):
        policy.objective(random_batch(layout=False))
    assert "layout_readout" not in {n.split(".")[0] for n, _ in build_policy(make_config("proposed")).named_parameters()}


def test_shared_view_read_out_is_one_map_applied_to_every_view():
    torch.manual_seed(0)
    settings = {"layout_weight": 1.0, "sample_latents": False}
    shared = build_policy(make_config("proposed", layout_stage="views_shared", **settings)).train()
    per_view = build_policy(make_config("proposed", layout_stage="views", **settings)).train()
    assert isinstance(shared.layout_readout, torch.nn.Linear)
    assert len(per_view.layout_readout) == len(shared.config.camera_names)
    batch = random_batch()
    objective = shared.objective(batch)
    # every view's prediction through the same map: the term equals the one of per-view
    # read-outs that are all copies of the shared one
    with torch.no_grad():
        for head in per_view.layout_readout:
            head.load_state_dict(shared.layout_readout.state_dict())
    per_view.load_state_dict({k: v for k, v in shared.state_dict().items() if not k.startswith("layout_readout")},
                             strict=False)
    assert per_view.objective(batch).metrics["layout"] == pytest.approx(objective.metrics["layout"], rel=1e-5)
    with pytest.raises(ValueError, match="layout_stage"):
        make_config("proposed", layout_weight=1.0, layout_stage="shared")


def test_random_shift_translates_whole_pixels_and_repeats_the_edges():
    g = torch.Generator().manual_seed(1)
    images = torch.randint(0, 256, (6, 2, 10, 12, 3), generator=g, dtype=torch.uint8)
    shifted = random_shift(images, 2, torch.Generator().manual_seed(5))
    assert shifted.shape == images.shape and shifted.dtype == torch.uint8
    offsets = torch.randint(0, 5, (6, 2), generator=torch.Generator().manual_seed(5)).tolist()
    for i, (dy, dx) in enumerate(offsets):
        padded = torch.nn.functional.pad(images[i].permute(0, 3, 1, 2).float(), (2, 2, 2, 2), mode="replicate")
        expected = padded[:, :, dy:dy + 10, dx:dx + 12].to(torch.uint8).permute(0, 2, 3, 1)
        assert torch.equal(shifted[i], expected)
        assert torch.equal(shifted[i, 0], shifted[i, 0]) and shifted[i, 1].shape == (10, 12, 3)
    assert any(o != [2, 2] for o in offsets)  # some sequences moved


@pytest.mark.parametrize("encoder", ENCODERS)
def test_every_encoder_exports_with_parity(exported, encoder):
    ckpt, out = exported("proposed", encoder=encoder, num_keypoints=4)
    policy = checkpoint.load(ckpt)
    assert policy.config.encoder == encoder  # saved in the checkpoint's config
    assert export_module.verify_parity(policy, out / "policy.onnx") <= export_module.PARITY_TOL
    worst, worst_telemetry = rollout_parity(ckpt, out)
    assert worst <= TOL and worst_telemetry <= TOL


@pytest.mark.parametrize("variant", ["mgu_recon", "concat_kl", "uniform_kl"])
def test_keypoints_work_in_the_other_mgu_rows(variant):
    torch.manual_seed(0)
    policy = build_policy(make_config(variant, encoder="keypoints", sample_latents=False,
                                      layout_weight=10.0)).train()
    objective = policy.objective(random_batch())
    objective.loss.backward()
    assert policy.encoders["top"].keypoints.scores.weight.grad.abs().sum() > 0


def _layout_of_file(path):
    """Synthetic episodes have no simulator state: a fixed function of the file's actions."""
    import h5py

    with h5py.File(path, "r") as f:
        action = f["action"][()]
    return np.concatenate([action, action[:, :2] * 2], axis=1)  # (T, 7)


def crash_then_resume(monkeypatch, run) -> None:
    """``run()`` killed (KeyboardInterrupt) at batch 6, i.e. batch 2 of epoch 2, then ``run()`` again."""
    real_augment, calls = train_module.augment_batch, {"n": 0}

    def crash_in_second_epoch(*args):
        calls["n"] += 1
        if calls["n"] == 6:
            raise KeyboardInterrupt
        return real_augment(*args)

    monkeypatch.setattr(train_module, "augment_batch", crash_in_second_epoch)
    with pytest.raises(KeyboardInterrupt):
        run()
    monkeypatch.setattr(train_module, "augment_batch", real_augment)
    run()


def straight_and_resumed(tiny_dataset, tmp_path, monkeypatch, overrides: dict, layout_fn=None) -> tuple[dict, dict]:
    """The last weights of a 3-epoch run trained straight through and of the same run killed in its
    second epoch and resumed (``crash_then_resume``); their metrics are in ``tmp_path/straight``."""
    from safetensors.torch import load_file

    def run(out):
        return train(tiny_dataset, "proposed", out, epochs=3, overrides=overrides, progress=False,
                     layout_fn=layout_fn)

    run(tmp_path / "straight")
    crash_then_resume(monkeypatch, lambda: run(tmp_path / "crashed"))
    return (load_file(tmp_path / "straight/last/model.safetensors"),
            load_file(tmp_path / "crashed/last/model.safetensors"))


AIMING = {"encoder": "keypoints", "num_keypoints": 3, "sample_latents": False, "layout_weight": 50.0, "layout_steps": 4,
          "layout_dim": 7, "shift_max_px": 1, "step_weighting": "per_step", "train_window": 6, "window_warmup": 2}


def test_training_with_every_option_resumes_bit_identical(tiny_dataset, tmp_path, monkeypatch):
    straight, resumed = straight_and_resumed(tiny_dataset, tmp_path, monkeypatch, {**SMALL_ARCH, **AIMING},
                                             _layout_of_file)
    assert straight.keys() == resumed.keys() and any("keypoints" in k for k in straight)
    assert all(torch.equal(straight[k], resumed[k]) for k in straight)
    lines = [json.loads(x) for x in (tmp_path / "straight/metrics.jsonl").read_text().splitlines()]
    assert "train_layout" in lines[0] and "val_layout" in lines[0]


def test_layout_weight_without_targets_is_refused(tiny_dataset, tmp_path):
    with pytest.raises(ValueError, match="layout targets"):
        train(tiny_dataset, "proposed", tmp_path / "run", epochs=1, overrides={**SMALL_ARCH, "layout_weight": 1.0},
              progress=False)
    with pytest.raises(ValueError, match="layout_dim"):
        train(tiny_dataset, "proposed", tmp_path / "run2", epochs=1, progress=False, layout_fn=_layout_of_file,
              overrides={**SMALL_ARCH, "layout_weight": 1.0})


@pytest.mark.parametrize("encoder", ENCODERS)
def test_act_backbone_takes_every_encoder(encoder):
    from tests.mgu_policy.export_helpers import SMALL_ACT

    torch.manual_seed(0)
    policy = build_policy(make_config("act", encoder=encoder, num_keypoints=3, **SMALL_ACT)).train()
    tokens = policy.tokens
    grid = sum(h * w for h, w in tokens.grid.values())
    assert tokens.num_tokens == grid + 1 + (9 if encoder == "keypoints" else 0)
    g = torch.Generator().manual_seed(0)
    batch = {"images": {cam: torch.randint(0, 256, (2, 6, h, w, 3), generator=g, dtype=torch.uint8)
                        for cam, (h, w) in SMALL_ACT["image_shapes"].items()},
             "task": torch.tensor([0, 3]), "action": torch.randn(2, 6, 5, generator=g),
             "mask": torch.ones(2, 6, dtype=torch.bool)}
    policy.objective(batch).loss.backward()
    first = tokens.backbones["top"].net[0].weight
    assert first.grad.abs().sum() > 0 and first.shape[1] == (3 if encoder == "paper" else 5)
    if encoder == "keypoints":
        assert tokens.keypoints["side"].scores.weight.grad.abs().sum() > 0


@pytest.mark.parametrize("encoder", ["coords", "keypoints"])
def test_act_with_each_encoder_exports_with_parity(exported, encoder):
    ckpt, out = exported("act", encoder=encoder, num_keypoints=3)
    assert checkpoint.load(ckpt).config.encoder == encoder
    worst, _ = rollout_parity(ckpt, out)
    assert worst <= TOL


def _blob_frames(n, shapes, seed=0):
    """Frames with one bright square whose centre is the target (x, y) in pixels."""
    rng = np.random.default_rng(seed)
    targets = rng.uniform(2, 10, size=(n, 2)).astype(np.float32)
    images = {}
    for cam, (h, w) in shapes.items():
        frames = np.zeros((n, h, w, 3), np.uint8)
        for i, (x, y) in enumerate(targets):
            frames[i, int(y) - 1:int(y) + 2, int(x) - 1:int(x) + 2] = 255
        images[cam] = frames
    return images, targets


def test_pretraining_teaches_the_encoders_to_read_positions():
    from mgu_policy.training.pretrain import localisation_rmse, pretrain_encoders

    arch = {k: v for k, v in SMALL_ARCH.items() if k not in ("batch_size", "crop_max_px")}
    config = make_config("proposed", **arch, image_shapes={"top": (16, 16), "side": (16, 20), "hand": (16, 20)},
                         crop_max_px=0)
    torch.manual_seed(0)
    encoders = build_policy(config).encoders
    images, targets = _blob_frames(200, config.image_shapes)
    held_images, held_targets = _blob_frames(100, config.image_shapes, seed=1)
    fit = pretrain_encoders(encoders, images, targets, steps=300, batch_size=32, lr=3e-3, seed=0)
    assert set(fit.metrics) == {"pretrain_loss_top", "pretrain_loss_side", "pretrain_loss_hand"}
    assert max(fit.metrics.values()) < 0.3  # 1 = knowing nothing
    rmse = localisation_rmse(encoders, fit, held_images, held_targets)
    assert max(float(r.max()) for r in rmse.values()) < 1.2  # pixels, on frames it never saw; spread 2.3
    with pytest.raises(ValueError, match="finite"):
        pretrain_encoders(encoders, images, targets * np.nan, steps=1)


def test_a_run_with_pretraining_records_it_and_resumes_bit_identical(tiny_dataset, tmp_path, monkeypatch):
    overrides = {**SMALL_ARCH, "pretrain_steps": 5, "pretrain_layouts": 12, "pretrain_batch": 4}
    calls = []

    def pretrain_fn(n):
        calls.append(n)
        return _blob_frames(n, {"top": (16, 16), "side": (16, 20), "hand": (16, 20)})

    def run(out):
        return train(tiny_dataset, "proposed", out, epochs=2, overrides=overrides, progress=False,
                     pretrain_fn=pretrain_fn)

    run(tmp_path / "straight")
    record = json.loads((tmp_path / "straight/pretrain.json").read_text())
    assert record["layouts"] == 12 and record["steps"] == 5 and "pretrain_loss_top" in record
    crash_then_resume(monkeypatch, lambda: run(tmp_path / "crashed"))
    assert calls == [12, 12]  # the resumed run does not pre-train again
    from safetensors.torch import load_file

    a = load_file(tmp_path / "straight/last/model.safetensors")
    b = load_file(tmp_path / "crashed/last/model.safetensors")
    assert all(torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(ValueError, match="pretrain_fn"):
        train(tiny_dataset, "proposed", tmp_path / "none", epochs=1, overrides=overrides, progress=False)


@pytest.mark.parametrize("field, value", [("lr", float("inf")), ("lr", float("nan")), ("layout_weight", float("inf")),
                                          ("brightness_range", [0.8, float("inf")]), ("kl_clip", 1e309)])
def test_non_finite_numbers_are_refused_with_the_field_named(field, value):
    with pytest.raises(ValueError, match=field):
        make_config("proposed", **{field: value})
    if field == "lr":
        with pytest.raises(ValueError, match="lr must be a finite number"):
            make_config("act", lr=value)


def test_weights_that_turn_non_finite_stop_the_run_naming_the_epoch(tiny_dataset, tmp_path, monkeypatch):
    from mgu_policy.training.loop import TrainingDivergedError

    real, calls = train_module.validate, {"n": 0}

    def poisoned(policy, *args, **kwargs):  # after the epoch's last optimiser step
        calls["n"] += 1
        if calls["n"] == 2:
            with torch.no_grad():
                next(policy.parameters()).fill_(float("inf"))
        return real(policy, *args, **kwargs)

    monkeypatch.setattr(train_module, "validate", poisoned)
    with pytest.raises(TrainingDivergedError, match="weights are not finite at epoch 2.*epoch 1"):
        train(tiny_dataset, "proposed", tmp_path / "run", epochs=3, overrides=dict(SMALL_ARCH), progress=False)
    from safetensors.torch import load_file

    last = load_file(tmp_path / "run/last/model.safetensors")  # epoch 1's, finite
    assert all(bool(torch.isfinite(v).all()) for v in last.values())
    assert len((tmp_path / "run/metrics.jsonl").read_text().splitlines()) == 1


def test_layout_to_head_feeds_the_read_out_to_both_heads_and_exports_with_parity(exported):
    torch.manual_seed(0)
    policy = build_policy(make_config("proposed", layout_weight=10.0, layout_to_head=True)).train()
    assert policy.head_now[0].in_features == 64 + 14 and policy.head_future[0].in_features == 64 + 14
    objective = policy.objective(random_batch())
    objective.loss.backward()
    assert policy.layout_readout.weight.grad.abs().sum() > 0
    with pytest.raises(ValueError, match="layout_to_head needs"):
        make_config("proposed", layout_to_head=True)
    with pytest.raises(ValueError, match="layout_to_head needs"):
        make_config("proposed", layout_weight=1.0, layout_stage="fused", layout_to_head=True)
    ckpt, out = exported("proposed", layout_weight=10.0, layout_to_head=True)
    assert export_module.verify_parity(checkpoint.load(ckpt), out / "policy.onnx") <= export_module.PARITY_TOL
    worst, _ = rollout_parity(ckpt, out)
    assert worst <= TOL


def test_layout_steps_counts_the_layout_terms_on_the_first_steps_only():
    torch.manual_seed(0)
    batch = random_batch(t=8)
    for extra in ({}, {"action_baseline": "task_step_layout"}):
        config = {"layout_weight": 10.0, "sample_latents": False, **extra}
        policy = build_policy(make_config("proposed", **config)).eval()
        if extra:
            policy.set_action_baseline(torch.zeros(5, 8, 5), torch.zeros(5, 8, 14, 5))
        every = policy.objective(batch).metrics
        early = {**batch, "mask": batch["mask"] & (torch.arange(8) < 3)}
        first = policy.objective(early).metrics  # the terms on the first 3 steps alone
        policy.config = make_config("proposed", **config, layout_steps=3)
        limited = policy.objective(batch).metrics
        assert limited["layout"] == pytest.approx(first["layout"], rel=1e-6)
        assert limited["layout"] != pytest.approx(every["layout"], rel=1e-3)
        assert limited["action"] == pytest.approx(every["action"], rel=1e-6)  # the action still on every step
        if extra:
            assert limited["layout_baseline"] == pytest.approx(first["layout_baseline"], rel=1e-6)
        policy.config = make_config("proposed", **config, layout_steps=8)
        assert policy.objective(batch).metrics["layout"] == pytest.approx(every["layout"], rel=1e-6)
    with pytest.raises(ValueError, match="layout_steps must be >= 0"):
        make_config("proposed", layout_steps=-1)
