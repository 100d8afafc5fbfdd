"""The one training loop: run folder, selection, exact resume, divergence, devices, and the
diagnostics every epoch records."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

import mgu_policy.training.loop as train_module
from mgu_policy import checkpoint
from mgu_policy.mgu.model import MGUPolicy
from mgu_policy.training.loop import TrainingDivergedError, resolve_device, train
from mgu_policy.variants import VARIANT_NAMES, VARIANTS
from tests.mgu_policy.synthetic import ACTION_NAMES, SMALL_ARCH
from tests.mgu_policy.test_model import ACT_PRESENT


def _train(data, out, variant="proposed", **kwargs):
    overrides = dict(SMALL_ARCH) if VARIANTS[variant].model == "mgu" else {}
    overrides.update(kwargs.pop("overrides", {}))
    return train(data, variant, out, overrides=overrides, progress=False, **kwargs)


def _params(run_dir):
    return load_file(run_dir / "model.safetensors")


def test_run_folder_holds_checkpoints_metrics_and_summary(tiny_dataset, tmp_path):
    summary = _train(tiny_dataset, tmp_path / "run", epochs=2)
    run = tmp_path / "run"
    for name in ("config.json", "metrics.jsonl", "summary.json", "last/model.safetensors",
                 "best/config.json", "training_state/state.pt"):
        assert (run / name).is_file(), name
    lines = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    assert [x["epoch"] for x in lines] == [1, 2]
    assert {"train_loss", "train_action", "train_kl", "val_loss", "val_action"} <= set(lines[0])
    best = min(lines, key=lambda x: x["val_loss"])
    assert summary["best_val_epoch"] == best["epoch"]
    assert summary["best_success_epoch"] is None
    assert summary["selected_by"] == "val_loss"
    assert json.loads((run / "summary.json").read_text())["epochs"] == 2
    assert isinstance(checkpoint.load(run / "best"), MGUPolicy)


@pytest.mark.parametrize("schedule", [{"lr_schedule": "constant", "warmup_steps": 0},
                                      {"lr_schedule": "cosine", "warmup_steps": 3}],
                         ids=["constant", "warmup_cosine"])
def test_resume_after_a_crash_gives_the_same_parameters(tiny_dataset, tmp_path, monkeypatch,
                                                        schedule):
    _train(tiny_dataset, tmp_path / "straight", epochs=3, overrides=schedule)

    if schedule["lr_schedule"] == "constant":  # a finished run, then more epochs (a cosine would be re-timed)
        _train(tiny_dataset, tmp_path / "crashed", epochs=1, overrides=schedule)
    calls = {"n": 0}
    real_augment = train_module.augment_batch

    def crash_in_second_epoch(*args):
        calls["n"] += 1
        if calls["n"] == 6:  # batch 2 of epoch 2 (4 batches per epoch)
            raise KeyboardInterrupt
        return real_augment(*args)

    monkeypatch.setattr(train_module, "augment_batch", crash_in_second_epoch)
    with pytest.raises(KeyboardInterrupt):
        _train(tiny_dataset, tmp_path / "crashed", epochs=3, overrides=schedule)
    monkeypatch.setattr(train_module, "augment_batch", real_augment)
    _train(tiny_dataset, tmp_path / "crashed", epochs=3, overrides=schedule)

    straight, resumed = _params(tmp_path / "straight/last"), _params(tmp_path / "crashed/last")
    assert straight.keys() == resumed.keys()
    for name in straight:
        assert torch.equal(straight[name], resumed[name]), name
    metrics = (tmp_path / "crashed/metrics.jsonl").read_text().splitlines()
    assert [json.loads(x)["epoch"] for x in metrics] == [1, 2, 3]
    straight_lines = (tmp_path / "straight/metrics.jsonl").read_text().splitlines()
    assert [json.loads(x)["lr"] for x in metrics] == [json.loads(x)["lr"] for x in straight_lines]


def test_resume_with_another_config_is_refused(tiny_dataset, tmp_path):
    _train(tiny_dataset, tmp_path / "run", epochs=1)
    with pytest.raises(ValueError, match=r"different config \(fields \['lr'\]\)"):
        _train(tiny_dataset, tmp_path / "run", epochs=2, overrides={"lr": 1e-3})


def test_nan_loss_stops_and_keeps_the_last_good_checkpoint(tiny_dataset, tmp_path, monkeypatch):
    real_objective, calls = MGUPolicy.objective, {"n": 0}

    def nan_in_epoch_two(self, batch):
        objective = real_objective(self, batch)
        calls["n"] += self.training
        return objective._replace(loss=objective.loss * float("nan")) if calls["n"] > 5 else objective

    monkeypatch.setattr(MGUPolicy, "objective", nan_in_epoch_two)
    with pytest.raises(TrainingDivergedError, match="not finite at epoch 2, batch 2.*epoch 1"):
        _train(tiny_dataset, tmp_path / "run", epochs=4)
    run = tmp_path / "run"
    assert json.loads((run / "summary.json").read_text())["status"] == "diverged"
    lines = (run / "metrics.jsonl").read_text().splitlines()
    assert len(lines) == 1
    assert all(torch.isfinite(v).all() for v in _params(run / "last").values())


def test_eval_success_selects_best_with_ties_broken_by_val_loss(tiny_dataset, tmp_path):
    rates = iter([0.2, 0.6, 0.6, 0.4])
    seen = []

    def eval_fn(policy):
        seen.append(policy.training)
        torch.rand(3)  # must not disturb training randomness
        return next(rates)

    summary = _train(tiny_dataset, tmp_path / "run", epochs=4, eval_fn=eval_fn, eval_every=1)
    lines = [json.loads(x) for x in (tmp_path / "run/metrics.jsonl").read_text().splitlines()]
    tied = [x for x in lines if x["success_rate"] == 0.6]
    assert summary["best_success_epoch"] == min(tied, key=lambda x: x["val_loss"])["epoch"]
    assert summary["best_success_rate"] == 0.6
    assert summary["best_val_epoch"] == min(lines, key=lambda x: x["val_loss"])["epoch"]
    assert summary["selected_by"] == "success_rate"
    assert seen == [False] * 4
    _train(tiny_dataset, tmp_path / "plain", epochs=4)
    plain = _params(tmp_path / "plain/last")
    for name, value in _params(tmp_path / "run/last").items():
        assert torch.equal(value, plain[name]), name


def test_keep_final_evaluates_the_last_epoch_while_success_is_only_recorded(tiny_dataset, tmp_path):
    rates = iter([0.9, 0.1, 0.2])  # epoch 1 would be selected by success
    summary = _train(tiny_dataset, tmp_path / "run", epochs=3, eval_fn=lambda p: next(rates),
                     eval_every=1, keep="final")
    run = tmp_path / "run"
    assert summary["selected_by"] == "final"
    assert summary["best_success_epoch"] == 1  # recorded, not used
    last, best = _params(run / "last"), _params(run / "best")
    assert all(torch.equal(value, best[name]) for name, value in last.items())
    with pytest.raises(ValueError, match="keep must be one of"):
        _train(tiny_dataset, tmp_path / "other", epochs=1, keep="latest")


def test_data_that_does_not_fit_the_config_is_refused(tiny_dataset, tmp_path):
    shapes = {"top": (48, 48), "side": (48, 64), "hand": (48, 64)}
    with pytest.raises(ValueError, match="dataset does not match the model config.*image_shapes"):
        _train(tiny_dataset, tmp_path / "run", epochs=1, overrides={"image_shapes": shapes})


@pytest.mark.skipif(torch.cuda.is_available(), reason="a CUDA device is present")
def test_cuda_asked_but_absent_is_a_clear_error():
    with pytest.raises(RuntimeError, match="--device cuda was asked for.*--device cpu"):
        resolve_device("cuda")
    with pytest.raises(ValueError, match="device must be 'cpu' or 'cuda"):
        resolve_device("tpu")


@pytest.mark.parametrize("variant", [
    pytest.param(n, marks=pytest.mark.skip(reason="mgu_policy.act.model absent"))
    if VARIANTS[n].model == "act" and not ACT_PRESENT else n for n in VARIANT_NAMES])
def test_every_variant_trains_through_the_same_loop(variant, tiny_dataset, tmp_path):
    overrides = {"chunk_size": 4, "dim_model": 32, "n_heads": 2, "dim_feedforward": 64,
                 "backbone_channels": (8, 8, 16, 16)} if variant == "act" else {}
    summary = _train(tiny_dataset, tmp_path / variant, variant, epochs=1, overrides=overrides)
    assert summary["status"] == "completed" and summary["model"] == VARIANTS[variant].model
    assert checkpoint.load(tmp_path / variant / "best").config.model == VARIANTS[variant].model


def test_training_never_imports_the_simulator():
    code = ("import sys, mgu_policy.training.loop, mgu_policy.checkpoint, mgu_policy.mgu.model; "
            "bad = {'mujoco', 'kitchen_sim'} & set(sys.modules); "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).parents[2])


# --- the diagnostics of metrics.jsonl --------------------------------------------------------

KL_DIAGNOSTICS = ("kl_raw_median", "kl_raw_p10", "kl_below_alpha_fraction", "view_var_median",
                  "view_gap_median", "view_gap_relative_median")
RMSE_KEYS = tuple(f"val_rmse_{name}" for name in ACTION_NAMES)


def _records(run):
    return [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]


def test_every_epoch_records_the_mgu_diagnostics_and_they_are_finite(tiny_dataset, tmp_path):
    _train(tiny_dataset, tmp_path / "run", "mgu_kl_recon", epochs=2)
    grads = tuple(f"grad_norm_encoder_{t}" for t in ("action", "future", "kl", "recon"))
    records = _records(tmp_path / "run")
    assert [r["epoch"] for r in records] == [1, 2]
    for r in records:
        for key in ("lr", *KL_DIAGNOSTICS, *grads, *RMSE_KEYS):
            assert math.isfinite(r[key]), (r["epoch"], key, r.get(key))
        assert 0.0 <= r["kl_below_alpha_fraction"] <= 1.0
        assert 0.0 <= r["kl_raw_p10"] <= r["kl_raw_median"]
        assert r["view_var_median"] > 0 and min(r[k] for k in grads) > 0
        assert r["view_gap_median"] > 0 and r["val_view_gap_median"] > 0  # views differ, a little
    # the RMSE is in physical units: squared and divided by the std it is the normalised MSE,
    # whose mean over joints is val_action (every tiny episode has all its steps)
    std = checkpoint.load(tmp_path / "run" / "last").action_std.tolist()
    normalised = [(r_j / s) ** 2 for r_j, s in zip((records[-1][k] for k in RMSE_KEYS), std,
                                                    strict=True)]
    assert sum(normalised) / len(normalised) == pytest.approx(records[-1]["val_action"], rel=1e-4)


def test_rows_write_the_gradient_of_the_terms_in_their_loss_only(tiny_dataset, tmp_path):
    _train(tiny_dataset, tmp_path / "run", "mgu_only", epochs=1)
    (record,) = _records(tmp_path / "run")
    assert {k for k in record if k.startswith("grad_norm_encoder_")} == {
        "grad_norm_encoder_action", "grad_norm_encoder_future"}
    assert set(KL_DIAGNOSTICS) <= set(record)  # the KL is measured, not trained


@pytest.mark.skipif(not ACT_PRESENT, reason="mgu_policy.act.model absent")
def test_act_records_the_joint_rmse_and_no_kl_or_gate_diagnostics(tiny_dataset, tmp_path):
    overrides = {"chunk_size": 4, "dim_model": 32, "n_heads": 2, "dim_feedforward": 64,
                 "backbone_channels": (8, 8, 16, 16)}
    _train(tiny_dataset, tmp_path / "run", "act", epochs=1, overrides=overrides)
    (record,) = _records(tmp_path / "run")
    assert all(math.isfinite(record[k]) for k in RMSE_KEYS)
    assert not {k for k in record if k.startswith(("kl_raw", "kl_below", "view_var", "grad_norm"))}


@pytest.mark.parametrize("reading, zero", [("literal", True), ("keep_direction", False)])
def test_above_alpha_only_the_literal_clip_puts_no_gradient_on_the_encoders(
        tiny_dataset, tmp_path, reading, zero):
    _train(tiny_dataset, tmp_path / "run", epochs=1,
           overrides={"kl_clip": 1e-3, "kl_reading": reading})
    (record,) = _records(tmp_path / "run")
    assert record["kl_below_alpha_fraction"] == 0.0 and record["kl_raw_p10"] > 1e-3
    assert (record["grad_norm_encoder_kl"] == 0.0) is zero
    assert record["grad_norm_encoder_action"] > 0


def test_the_diagnostics_do_not_change_what_is_trained(tiny_dataset, tmp_path, monkeypatch):
    _train(tiny_dataset, tmp_path / "measured", "mgu_kl_recon", epochs=2)
    monkeypatch.setattr(train_module, "term_grad_norms", lambda parts, params: {})
    _train(tiny_dataset, tmp_path / "plain", "mgu_kl_recon", epochs=2)
    measured, plain = _params(tmp_path / "measured/last"), _params(tmp_path / "plain/last")
    for name, value in measured.items():
        assert torch.equal(value, plain[name]), name
    assert "grad_norm_encoder_kl" not in _records(tmp_path / "plain")[0]
