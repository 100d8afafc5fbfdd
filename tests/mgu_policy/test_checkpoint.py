"""A checkpoint folder that is missing, corrupt or mismatching gives an error naming the fix."""

import pytest
import torch

from mgu_policy import checkpoint
from mgu_policy.variants import build_policy
from tests.mgu_policy.synthetic import small_config


@pytest.fixture
def saved(tmp_path, tiny_meta):
    torch.manual_seed(0)
    policy = build_policy(small_config("proposed", tiny_meta))
    policy.set_action_stats(torch.arange(5.0), torch.full((5,), 2.0))
    return checkpoint.save(policy, tmp_path / "ckpt"), policy


def test_round_trip_keeps_normaliser_and_leaves_no_temporary_files(saved):
    run_dir, policy = saved
    assert sorted(p.name for p in run_dir.iterdir()) == ["config.json", "model.safetensors"]
    loaded = checkpoint.load(run_dir)
    assert torch.equal(loaded.action_mean, torch.arange(5.0))
    assert torch.equal(loaded.action_std, torch.full((5,), 2.0))
    assert not loaded.training
    for (name, a), b in zip(policy.state_dict().items(), loaded.state_dict().values(),
                            strict=True):
        assert torch.equal(a, b), name


def test_missing_weights_or_config(saved):
    run_dir, _ = saved
    (run_dir / "model.safetensors").unlink()
    with pytest.raises(FileNotFoundError, match="model.safetensors.*incomplete"):
        checkpoint.load(run_dir)
    (run_dir / "config.json").unlink()
    with pytest.raises(FileNotFoundError, match="config.json"):
        checkpoint.load(run_dir)


def test_corrupt_weights(saved):
    run_dir, _ = saved
    data = (run_dir / "model.safetensors").read_bytes()
    (run_dir / "model.safetensors").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="model.safetensors is corrupt"):
        checkpoint.load(run_dir)


def test_corrupt_config(saved):
    run_dir, _ = saved
    (run_dir / "config.json").write_text('{"model": "mgu", "fusion": ')
    with pytest.raises(ValueError, match="config.json is not valid JSON"):
        checkpoint.load(run_dir)


def test_weights_of_another_model_do_not_load(saved, tiny_meta, tmp_path):
    run_dir, _ = saved
    other = checkpoint.save(build_policy(small_config("mgu_recon", tiny_meta)), tmp_path / "o")
    (run_dir / "config.json").write_bytes((other / "config.json").read_bytes())
    with pytest.raises(ValueError, match="does not match .*config.json.*missing .*decoders"):
        checkpoint.load(run_dir)
