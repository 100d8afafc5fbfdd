"""Tests of the modified ACT baseline (mgu_policy.act)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from mgu_policy import checkpoint
from mgu_policy.act.chunks import gather_chunks, masked_l1, random_steps, strided_steps
from mgu_policy.act.config import ACTConfig
from mgu_policy.act.model import ACTPolicy
from mgu_policy.mgu.config import config_to_dict
from mgu_policy.registry import config_from_dict
from mgu_policy.robot.ensemble import TemporalEnsembler
from mgu_policy.training.data import DatasetMeta
from mgu_policy.training.loop import train
from mgu_policy.variants import build_policy, make_config

torch.set_num_threads(1)

TINY = dict(backbone_channels=(8, 8, 16, 16), dim_model=32, n_heads=4, dim_feedforward=64,
            n_encoder_layers=1, n_decoder_layers=1, n_vae_encoder_layers=1, chunk_size=5)


def tiny_config(**overrides) -> ACTConfig:
    return ACTConfig(**{**TINY, **overrides})


def make_batch(config: ACTConfig, lengths=(12, 9, 5), steps: int = 12, seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    b = len(lengths)
    mask = torch.arange(steps)[None, :] < torch.tensor(lengths)[:, None]
    images = {cam: torch.randint(0, 256, (b, steps, *config.image_shapes[cam], 3), generator=g,
                                 dtype=torch.uint8) for cam in config.camera_names}
    action = torch.randn(b, steps, config.action_dim, generator=g) * mask[..., None]
    task = torch.arange(b) % config.num_tasks
    return {"images": images, "task": task, "action": action, "mask": mask}


def observation(config: ACTConfig, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {cam: rng.integers(0, 256, (*config.image_shapes[cam], 3), dtype=np.uint8)
            for cam in config.camera_names}


# --- temporal ensembling -----------------------------------------------------------------


def offline_ensemble(chunks: torch.Tensor, decay: float) -> torch.Tensor:
    """Step t: chunks[s][t - s] over s = max(0, t-k+1) .. t, weighted exp(-m i), oldest i = 0."""
    steps, k, _ = chunks.shape
    out = []
    for t in range(steps):
        sources = range(max(0, t - k + 1), t + 1)  # oldest first
        preds = [chunks[s, t - s] for s in sources]
        weights = [math.exp(-decay * i) for i in range(len(preds))]
        out.append(sum(w * p for w, p in zip(weights, preds, strict=True)) / sum(weights))
    return torch.stack(out)


@pytest.mark.parametrize("decay", [0.01, 0.5])
def test_temporal_ensembling_matches_offline_weighted_average(decay):
    k, steps = 4, 11
    chunks = torch.randn(steps, k, 3, generator=torch.Generator().manual_seed(1),
                         dtype=torch.float64)
    ensembler = TemporalEnsembler(k, decay)
    online = np.stack([ensembler.update(c.numpy()) for c in chunks])
    assert online.dtype == np.float64
    np.testing.assert_allclose(online, offline_ensemble(chunks, decay).numpy(), rtol=0, atol=1e-12)
    assert ensembler.last_count == k
    last = torch.stack([chunks[s, steps - 1 - s] for s in range(steps - k, steps)])
    assert ensembler.last_spread == pytest.approx(float(last.std(0).mean()), abs=1e-12)
    ensembler.reset()
    np.testing.assert_array_equal(ensembler.update(chunks[5].numpy()), chunks[5, 0].numpy())
    assert ensembler.last_count == 1 and ensembler.last_spread == 0.0


def test_policy_act_ensembles_chunks_and_denormalises(monkeypatch):
    config = tiny_config(ensemble_decay=0.3)
    policy = ACTPolicy(config)
    mean, std = torch.tensor([1.0, -2.0, 0.5, 0.0, 3.0]), torch.tensor([2.0, 0.5, 1.0, 4.0, 0.1])
    policy.set_action_stats(mean, std)
    chunks = torch.randn(9, config.chunk_size, config.action_dim,
                         generator=torch.Generator().manual_seed(2))
    calls = iter(chunks)
    monkeypatch.setattr(policy, "predict_chunk", lambda images, task, z=None: next(calls)[None])
    policy.reset()
    actions = np.stack([policy.act(observation(config, i), task=1) for i in range(9)])
    expected = offline_ensemble(chunks, 0.3) * std + mean
    np.testing.assert_allclose(actions, expected.numpy(), rtol=1e-5, atol=1e-5)
    assert policy.telemetry()["ensemble_count"] == config.chunk_size


def test_open_loop_mode_executes_each_chunk_then_requeries(monkeypatch):
    config = tiny_config(temporal_ensemble=False)
    policy = ACTPolicy(config)
    chunks = torch.randn(3, config.chunk_size, config.action_dim)
    calls = iter(chunks)
    monkeypatch.setattr(policy, "predict_chunk", lambda images, task, z=None: next(calls)[None])
    obs = observation(config, 0)
    actions = np.stack([policy.act(obs, 0) for _ in range(2 * config.chunk_size)])
    np.testing.assert_allclose(actions, chunks[:2].reshape(-1, config.action_dim).numpy())


# --- sampling and the padding mask ---------------------------------------------------------


def test_sampled_steps_are_real_and_distinct():
    mask = torch.arange(10)[None, :] < torch.tensor([10, 3, 1, 7])[:, None]
    seq, step = random_steps(mask, 4, torch.Generator().manual_seed(0))
    assert mask[seq, step].all()
    assert torch.bincount(seq, minlength=4).tolist() == [4, 3, 1, 4]
    assert len({(int(s), int(t)) for s, t in zip(seq, step, strict=True)}) == len(seq)
    seq, step = strided_steps(mask, 3)
    assert [(int(s), int(t)) for s, t in zip(seq, step, strict=True)] == [
        (0, 0), (0, 3), (0, 6), (0, 9), (1, 0), (2, 0), (3, 0), (3, 3), (3, 6)]


def test_chunk_targets_are_shifted_actions_with_validity():
    config = tiny_config(chunk_size=4)
    batch = make_batch(config, lengths=(6, 3), steps=6)
    s = gather_chunks(batch, torch.tensor([0, 1]), torch.tensor([3, 1]), 4)
    torch.testing.assert_close(s.action[0, :3], batch["action"][0, 3:6])
    torch.testing.assert_close(s.action[1, :2], batch["action"][1, 1:3])
    assert s.valid.tolist() == [[True, True, True, False], [True, True, False, False]]
    assert (s.action[~s.valid] == 0).all()
    torch.testing.assert_close(s.images["side"][1], batch["images"]["side"][1, 1])


def test_masked_l1_averages_over_valid_entries_only():
    pred = torch.zeros(2, 3, 2)
    target = torch.full((2, 3, 2), 1e6)
    valid = torch.tensor([[True, False, False], [True, True, False]])
    target[valid] = torch.tensor([[1.0, 3.0], [2.0, 2.0], [0.0, 4.0]])
    assert masked_l1(pred, target, valid).item() == pytest.approx(2.0)


@pytest.mark.parametrize("training", [True, False])
def test_padded_targets_do_not_change_the_loss(training):
    config = tiny_config(samples_per_sequence=12, eval_stride=1)
    policy = ACTPolicy(config).train(training)
    batch = make_batch(config, lengths=(12, 7, 3))

    def loss_of(b):
        torch.manual_seed(0)
        return policy(b)[0]

    garbage = {**batch, "action": batch["action"].clone()}
    garbage["action"][~batch["mask"]] = torch.randn(int((~batch["mask"]).sum()), 5) * 1e6
    garbage["action"][2, 5] = float("nan")
    for cam in config.camera_names:  # padded frames are never an input either
        frames = garbage["images"][cam] = batch["images"][cam].clone()
        frames[~batch["mask"]] = 255 - frames[~batch["mask"]]
    assert torch.equal(loss_of(batch), loss_of(garbage))

    real = {**batch, "action": batch["action"].clone()}
    real["action"][2, 1] += 10.0  # a real step does count
    assert not torch.equal(loss_of(batch), loss_of(real))


# --- architecture ------------------------------------------------------------------------


def test_each_camera_has_its_own_backbone():
    config = tiny_config()
    policy = ACTPolicy(config).eval()
    backbones = policy.tokens.backbones
    ids = {cam: {id(p) for p in backbones[cam].parameters()} for cam in config.camera_names}
    cams = list(ids)
    for i, a in enumerate(cams):
        for b in cams[i + 1:]:
            assert not ids[a] & ids[b], f"{a} and {b} share backbone parameters"

    batch = make_batch(config, lengths=(1,), steps=1)
    images = {cam: x[:, 0] for cam, x in batch["images"].items()}
    grid = policy.tokens.grid
    sizes = [h * w for h, w in (grid[c] for c in config.camera_names)]
    bounds = np.cumsum([1, *sizes])  # the task token leads
    with torch.no_grad():
        before = policy.tokens(images, batch["task"])
        for p in backbones["side"].parameters():
            p.add_(0.5 * torch.randn_like(p))
        after = policy.tokens(images, batch["task"])
    span = {cam: slice(bounds[i], bounds[i + 1]) for i, cam in enumerate(config.camera_names)}
    assert after.shape[1] == bounds[-1]
    assert torch.equal(before[:, span["top"]], after[:, span["top"]])
    assert torch.equal(before[:, span["hand"]], after[:, span["hand"]])
    assert not torch.allclose(before[:, span["side"]], after[:, span["side"]])


@pytest.mark.parametrize("conditioning", ["concat", "token", "both"])
def test_task_label_changes_the_predicted_chunk(conditioning):
    config = tiny_config(task_conditioning=conditioning)
    policy = ACTPolicy(config).eval()
    batch = make_batch(config, lengths=(1,), steps=1)
    images = {cam: x[:1, 0].expand(5, -1, -1, -1) for cam, x in batch["images"].items()}
    with torch.no_grad():
        chunks = policy.predict_chunk(images, torch.arange(5))
    for a in range(5):
        for b in range(a + 1, 5):
            assert (chunks[a] - chunks[b]).abs().max() > 1e-4, (a, b)


def test_missing_camera_is_blanked():
    config = tiny_config()
    policy = ACTPolicy(config).eval()
    obs = observation(config, 0)
    full = policy.act(obs, 0)
    policy.reset()
    blanked = policy.act({**obs, "hand": None}, 0)
    policy.reset()
    zeros = policy.act({**obs, "hand": np.zeros_like(obs["hand"])}, 0)
    np.testing.assert_array_equal(blanked, zeros)
    assert not np.allclose(full, blanked)
    with pytest.raises(ValueError, match="hand"):
        policy.act({**obs, "hand": obs["hand"][:, :10]}, 0)


# --- config, factory, checkpoint -------------------------------------------------------------


def test_config_json_round_trip_and_validation():
    config = ACTConfig(chunk_size=12, backbone_channels=[16, 32, 64, 64])
    again = ACTConfig.from_json(config.to_json())
    assert again == config
    assert config_from_dict(config_to_dict(config)) == config
    with pytest.raises(ValueError, match="'concat', 'token', 'both'"):
        ACTConfig(task_conditioning="film")
    with pytest.raises(ValueError, match="valid fields"):
        ACTConfig.from_dict({**config.to_dict(), "n_layers": 3})
    with pytest.raises(ValueError, match="image_shapes"):
        ACTConfig(camera_names=("top", "side", "wrist"))


def test_build_policy_from_the_variant_registry():
    meta = DatasetMeta(camera_names=("top", "hand"),
                       image_shapes={"top": (48, 48), "hand": (48, 64)},
                       action_names=("a", "b", "c"), task_names=("x", "y"))
    config = make_config("act", meta, **TINY)
    policy = build_policy(config)
    assert isinstance(policy, ACTPolicy)
    assert set(policy.tokens.backbones) == {"top", "hand"}
    assert policy.act(observation(config, 0), task=1).shape == (3,)


def test_checkpoint_round_trip_gives_identical_actions(tmp_path):
    config = tiny_config()
    torch.manual_seed(0)
    policy = ACTPolicy(config)
    policy.set_action_stats(torch.linspace(-1, 1, 5), torch.linspace(0.5, 2, 5))
    checkpoint.save(policy, tmp_path / "run")
    loaded = checkpoint.load(tmp_path / "run")
    assert isinstance(loaded, ACTPolicy) and loaded.config == config
    policy.eval()
    for p in (policy, loaded):
        p.reset()
    for i in range(2 * config.chunk_size):
        obs = observation(config, i)
        np.testing.assert_array_equal(policy.act(obs, i % 5), loaded.act(obs, i % 5))


# --- learning ----------------------------------------------------------------------------


def test_overfits_a_tiny_dataset():
    """300 steps on 4 sequences of 8 steps: the deployed (z = 0) L1 falls by a large factor."""
    config = tiny_config(dropout=0.0, samples_per_sequence=8, eval_stride=1, lr=5e-4,
                         crop_max_px=0, brightness_range=(1.0, 1.0),
                         occlusion_prob=0.0, target_noise_std=0.0,
                         image_shapes={"top": (16, 16), "side": (16, 16), "hand": (16, 16)})
    torch.manual_seed(0)
    policy = ACTPolicy(config)
    batch = make_batch(config, lengths=(8, 8, 6, 8), steps=8, seed=3)
    t = torch.arange(8, dtype=torch.float32)
    batch["action"] = (torch.stack([torch.sin(t * (i + 1) / 4) for i in range(4)])[..., None]
                       * torch.linspace(-1, 1, 5) * batch["mask"][..., None])

    def eval_l1() -> float:
        policy.eval()
        with torch.no_grad():
            return policy(batch)[1]["l1"]

    start = eval_l1()
    optimizer = torch.optim.AdamW(policy.parameters(), lr=config.lr)
    policy.train()
    for _ in range(300):
        loss, _ = policy(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    end = eval_l1()
    assert end < start / 4, (start, end)  # 0.72 -> 0.09 here; >= 5x over 4 init seeds


def test_shared_training_loop_trains_and_checkpoints_act(tiny_dataset, tmp_path):
    summary = train(tiny_dataset, "act", tmp_path / "run", epochs=2, progress=False,
                    overrides={**TINY, "batch_size": 5})
    assert summary["status"] == "completed" and summary["model"] == "act"
    lines = (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()
    records = [json.loads(line) for line in lines]
    assert [r["epoch"] for r in records] == [1, 2]
    assert all(math.isfinite(r["train_l1"]) and math.isfinite(r["val_l1"]) for r in records)
    policy = checkpoint.load(tmp_path / "run" / "best")
    assert isinstance(policy, ACTPolicy)
    assert not torch.equal(policy.action_std, torch.ones(5))  # the loop set the normaliser


def test_the_loop_augments_acts_sampled_frames_in_the_one_place_augmentation_happens(tiny_dataset, tmp_path,
                                                                                      monkeypatch):
    import mgu_policy.training.loop as loop

    seen = []
    real = loop.augment_batch

    def noting(batch, params, generator):
        seen.append({cam: tuple(x.shape) for cam, x in batch["images"].items()})
        return real(batch, params, generator)

    monkeypatch.setattr(loop, "augment_batch", noting)
    train(tiny_dataset, "act", tmp_path / "act", epochs=1, progress=False, overrides={**TINY, "batch_size": 5})
    train(tiny_dataset, "proposed", tmp_path / "mgu", epochs=1, progress=False, overrides={"batch_size": 5})
    act_steps, mgu_steps = seen[:len(seen) // 2], seen[len(seen) // 2:]
    assert act_steps and all(shape[1] == 1 for step in act_steps for shape in step.values())  # one frame each
    assert all(shape[1] > 1 for step in mgu_steps for shape in step.values())  # whole sequences
