"""A run parked mid-training and restored elsewhere resumes to the same parameters."""

import json

import pytest
import torch
from safetensors.torch import load_file

import mgu_policy.training.loop as train_module
from mgu_policy.training.parking import main, park, restore
from tests.mgu_policy.test_train import _train


def _crash_in_epoch_two(monkeypatch):
    calls, real = {"n": 0}, train_module.augment_batch

    def augment(*args):
        calls["n"] += 1
        if calls["n"] == 6:  # batch 2 of epoch 2 (4 batches per epoch)
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(train_module, "augment_batch", augment)
    return real


def test_parked_run_restored_elsewhere_resumes_exactly(tiny_dataset, tmp_path, monkeypatch):
    _train(tiny_dataset, tmp_path / "straight", epochs=3)
    real = _crash_in_epoch_two(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        _train(tiny_dataset, tmp_path / "machine_a/run", epochs=3)
    monkeypatch.setattr(train_module, "augment_batch", real)

    record = park(tmp_path / "machine_a/run", tmp_path / "repo/parked/run")
    assert (record["epoch"], record["epochs"]) == (1, 3)
    assert not (tmp_path / "repo/parked/run/last").exists()
    restore(tmp_path / "repo/parked/run", tmp_path / "machine_b/run")
    _train(tiny_dataset, tmp_path / "machine_b/run", epochs=3)

    straight = load_file(tmp_path / "straight/last/model.safetensors")
    resumed = load_file(tmp_path / "machine_b/run/last/model.safetensors")
    assert straight.keys() == resumed.keys()
    assert all(torch.equal(straight[k], resumed[k]) for k in straight)
    lines = (tmp_path / "machine_b/run/metrics.jsonl").read_text().splitlines()
    assert [json.loads(x)["epoch"] for x in lines] == [1, 2, 3]


def test_park_refuses_a_finished_run_and_restore_an_existing_one(tiny_dataset, tmp_path, capsys):
    _train(tiny_dataset, tmp_path / "run", epochs=1)
    with pytest.raises(ValueError, match="finished training"):
        park(tmp_path / "run", tmp_path / "parked")
    assert not (tmp_path / "parked").exists()
    assert main(["park", str(tmp_path / "nothing"), str(tmp_path / "parked")]) == 2
    assert "holds no training_state" in capsys.readouterr().err

    (tmp_path / "run/summary.json").unlink()  # as if it had stopped before the end
    with (tmp_path / "run/metrics.jsonl").open("a") as f:  # parked while epoch 2's line is written
        f.write('{"epoch": 2, "train_lo')
    park(tmp_path / "run", tmp_path / "parked")
    lines = (tmp_path / "parked/metrics.jsonl").read_text().splitlines()
    assert [json.loads(x)["epoch"] for x in lines] == [1]
    with pytest.raises(FileExistsError, match="resume it"):
        restore(tmp_path / "parked", tmp_path / "run")
    with pytest.raises(FileNotFoundError, match="not a parked run"):
        restore(tmp_path / "run", tmp_path / "elsewhere")
