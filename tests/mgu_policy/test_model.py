"""Every registry row builds, trains a step, round-trips a checkpoint exactly, and acts."""

import importlib.util

import numpy as np
import pytest
import torch

from mgu_policy import checkpoint
from mgu_policy.mgu.model import MGUPolicy
from mgu_policy.training.data import action_stats, batches, load_split
from mgu_policy.variants import VARIANT_NAMES, VARIANTS, build_policy
from tests.mgu_policy.synthetic import small_config

ACT_PRESENT = importlib.util.find_spec("mgu_policy.act.model") is not None


def _variant_param(name):
    if VARIANTS[name].model == "act" and not ACT_PRESENT:
        return pytest.param(name, marks=pytest.mark.skip(reason="mgu_policy.act.model absent"))
    return name


ALL = [_variant_param(n) for n in VARIANT_NAMES]
MGU_FAMILY = [n for n in VARIANT_NAMES if VARIANTS[n].model == "mgu"]


@pytest.fixture(scope="module")
def train_batch(tiny_dataset):
    data = load_split(tiny_dataset, "train")
    mean, std = action_stats(data)
    batch = next(batches(data.normalised(mean, std), 5, generator=torch.Generator().manual_seed(0)))
    return batch, mean, std


def _policy(variant, meta, mean, std):
    torch.manual_seed(0)
    policy = build_policy(small_config(variant, meta))
    policy.set_action_stats(mean, std)
    return policy


def _frames(batch, t, i=0):
    return {cam: x[i, t].numpy() for cam, x in batch["images"].items()}


@pytest.mark.parametrize("variant", ALL)
def test_variant_forward_backward_and_exact_checkpoint_round_trip(variant, tiny_meta,
                                                                   train_batch, tmp_path):
    batch, mean, std = train_batch
    policy = _policy(variant, tiny_meta, mean, std)
    loss, terms = policy(batch)
    assert torch.isfinite(loss) and isinstance(terms, dict)
    loss.backward()
    grads = [p.grad for p in policy.parameters() if p.requires_grad]
    assert any(g is not None and float(g.abs().sum()) > 0 for g in grads)
    if VARIANTS[variant].model == "mgu":
        assert all(g is not None for g in grads)

    checkpoint.save(policy, tmp_path / "ckpt")
    loaded = checkpoint.load(tmp_path / "ckpt")
    assert type(loaded) is type(policy)
    policy.eval()
    with torch.no_grad():
        assert torch.equal(policy(batch)[0], loaded(batch)[0])
    policy.reset()
    loaded.reset()
    for t in range(4):
        assert np.array_equal(policy.act(_frames(batch, t), 2), loaded.act(_frames(batch, t), 2))


@pytest.mark.parametrize("variant", MGU_FAMILY)
def test_act_replays_eval_forward_and_reports_telemetry(variant, tiny_meta, train_batch):
    batch, mean, std = train_batch
    policy = _policy(variant, tiny_meta, mean, std).eval()
    one = {k: (v[:1] if k != "images" else {c: x[:1] for c, x in v.items()}) for k, v in
           batch.items()}
    with torch.no_grad():
        _, terms = policy(one)
    policy.reset()
    steps = one["mask"].shape[1]
    preds = [policy.act(_frames(one, t), int(one["task"][0])) for t in range(steps)]
    normalised = (torch.tensor(np.stack(preds)) - mean) / std
    mse = float((normalised - one["action"][0]).square().mean())
    assert mse == pytest.approx(terms["action"], rel=1e-4)

    tele = policy.telemetry()
    assert tele["gate_weights"].shape == (3, 16)
    np.testing.assert_allclose(tele["gate_weights"].sum(0), np.ones(16), rtol=1e-5)
    assert tele["view_latents"].shape == (3, 16) and tele["fused_latent"].shape == (16,)
    np.testing.assert_allclose(
        tele["fused_latent"], (tele["gate_weights"] * tele["view_latents"]).sum(0), rtol=1e-5,
        atol=1e-6)


def test_act_is_stateful_and_reset_restarts(tiny_meta, train_batch):
    batch, mean, std = train_batch
    policy = _policy("proposed", tiny_meta, mean, std).eval()
    frames = _frames(batch, 0)
    first, second = policy.act(frames, 0), policy.act(frames, 0)
    assert not np.array_equal(first, second)
    policy.reset()
    assert policy.telemetry() == {}
    assert np.array_equal(policy.act(frames, 0), first)
    assert first.dtype == np.float32 and first.shape == (5,)


def test_missing_camera_is_a_blank_frame_or_a_renormalised_gate(tiny_meta, train_batch):
    batch, mean, std = train_batch
    policy = _policy("proposed", tiny_meta, mean, std).eval()
    frames = _frames(batch, 0)
    blanked = {**frames, "hand": np.zeros_like(frames["hand"])}
    missing = {k: v for k, v in frames.items() if k != "hand"}
    policy.reset()
    a = policy.act(blanked, 1)
    policy.reset()
    assert np.array_equal(policy.act(missing, 1), a)
    assert policy.act({**frames, "side": None}, 1).shape == (5,)

    policy.config.missing_view = "renormalise"
    policy.reset()
    policy.act(missing, 1)
    weights = policy.telemetry()["gate_weights"]
    assert np.array_equal(weights[2], np.zeros(16, dtype=np.float32))
    np.testing.assert_allclose(weights.sum(0), np.ones(16), rtol=1e-5)


def test_wrong_image_shape_is_a_clear_error(tiny_meta, train_batch):
    batch, mean, std = train_batch
    policy = _policy("proposed", tiny_meta, mean, std)
    frames = {**_frames(batch, 0), "top": np.zeros((48, 48, 3), dtype=np.uint8)}
    with pytest.raises(ValueError, match=r"camera 'top' image must be \(16, 16, 3\)"):
        policy.act(frames, 0)


def test_training_mode_samples_and_eval_mode_uses_means(tiny_meta, train_batch):
    batch, mean, std = train_batch
    policy = _policy("proposed", tiny_meta, mean, std)
    with torch.no_grad():
        assert not torch.equal(policy(batch)[0], policy(batch)[0])
        policy.eval()
        assert torch.equal(policy(batch)[0], policy(batch)[0])


def test_model_overfits_a_tiny_dataset(tiny_dataset, tiny_meta):
    data = load_split(tiny_dataset, "train")
    mean, std = action_stats(data)
    batch = next(batches(data.normalised(mean, std), len(data)))
    torch.manual_seed(0)
    policy = MGUPolicy(small_config("proposed", tiny_meta))
    optimizer = torch.optim.AdamW(policy.parameters(), lr=2e-3)
    losses = []
    for _ in range(150):
        loss, terms = policy(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(terms["action"])
    assert losses[-1] < losses[0] / 15, (losses[0], losses[-1])


def test_objective_parts_sum_to_the_loss_and_samples_cover_the_real_steps(tiny_meta, train_batch):
    batch, mean, std = train_batch
    batch = {**batch, "mask": batch["mask"].clone()}
    batch["mask"][:2, -3:] = False  # two sequences end early
    real = int(batch["mask"].sum())
    policy = _policy("mgu_kl_recon", tiny_meta, mean, std)
    objective = policy.objective(batch)
    assert set(objective.parts) == {"action", "future", "kl", "recon"}
    torch.testing.assert_close(sum(objective.parts.values()), objective.loss)
    c = policy.config
    torch.testing.assert_close(objective.parts["kl"], c.lambda3 * torch.tensor(objective.metrics["kl"]))
    s = objective.samples
    views = len(c.camera_names)
    assert s["kl_raw"].shape == s["kl_below_alpha"].shape == (real,)
    assert s["view_var"].shape == (real * views * c.latent_dim,)
    assert s["action_sq_err"].shape == (real, c.action_dim)
    assert torch.equal(s["kl_below_alpha"], (s["kl_raw"] < c.kl_clip).float())
    assert bool((s["kl_raw"] >= 0).all()) and not any(v.requires_grad for v in s.values())
    # the training term is the bounded KL averaged over the real steps: literal, min(K, alpha)
    torch.testing.assert_close(torch.tensor(objective.metrics["kl"]),
                               s["kl_raw"].clamp(max=c.kl_clip).mean())
    loss, metrics = policy(batch)
    assert set(metrics) == set(objective.metrics)


def test_bounded_latents_stay_inside_the_bounds_on_both_encoder_paths(tiny_meta, train_batch):
    batch, mean, std = train_batch
    torch.manual_seed(0)
    policy = build_policy(small_config("proposed", tiny_meta, latent_mean_bound=0.05,
                                       min_variance=0.01))
    policy.set_action_stats(mean, std)
    policy.eval()
    with torch.no_grad():
        fast_loss, _ = policy(batch)
        policy.batched_views = False
        plain_loss, _ = policy(batch)
    torch.testing.assert_close(fast_loss, plain_loss)
    for path in (True, False):
        policy.batched_views = path
        policy.reset()
        for t in range(3):
            policy.act(_frames(batch, t), 1)
            telemetry = policy.telemetry()
            assert np.abs(telemetry["view_latents"]).max() < 0.05
            assert telemetry["view_variances"].min() >= 0.01
