"""`mgu table`: an interrupted or repeated run reuses finished trainings and cached rollouts."""

import argparse
import json

from benchmarks.cli.table import table_request
from benchmarks.protocol import rollout
from benchmarks.study.run import run_table


def _args(tmp_path, data):
    return argparse.Namespace(
        data=data, out=tmp_path / "results" / "table1", runs=tmp_path / "runs", variants=["mgu_only"],
        rollouts=1, train_seeds=1, epochs=1, act_epochs=None, selection_rollouts=0, eval_every=1,
        workers=1, device="cpu", cache=tmp_path / "cache", dask=None, keep="best")


def test_table_rerun_redoes_no_training_and_no_rollout(tmp_path, small_dataset, monkeypatch):
    args = _args(tmp_path, small_dataset)
    assert run_table(table_request(args), "mgu table (test)") == 0
    first = json.loads(args.out.with_suffix(".json").read_text())["rows"]
    assert first["mgu_only"]["overall"]["n"] == 5

    def must_not_run(*a, **k):
        raise AssertionError("redone work")

    import mgu_policy.training.loop

    monkeypatch.setattr(mgu_policy.training.loop, "train", must_not_run)
    monkeypatch.setattr(rollout, "run_rollout", must_not_run)
    assert run_table(table_request(args), "mgu table (test)") == 0
    again = json.loads(args.out.with_suffix(".json").read_text())["rows"]
    assert again == first
    md = args.out.with_suffix(".md").read_text()
    assert "MGU only" in md and "(5/10)" in md  # the paper's cell beside ours


def test_a_finished_run_is_refused_for_other_data_or_another_config(tmp_path, small_dataset):
    import shutil

    import pytest

    from benchmarks.study.table import train_row

    run = tmp_path / "runs" / "mgu_only_seed0"
    train_row(small_dataset, "mgu_only", run, 1, 0, "cpu", 0, 1)
    assert train_row(small_dataset, "mgu_only", run, 1, 0, "cpu", 0, 1) == run  # same: reused

    other = tmp_path / "other_data"
    shutil.copytree(small_dataset, other)
    manifest = json.loads((other / "manifest.json").read_text())
    manifest["episodes"] = manifest["episodes"][1:]  # one episode fewer
    (other / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match="finished run with dataset .* fingerprint"):
        train_row(other, "mgu_only", run, 1, 0, "cpu", 0, 1)
    with pytest.raises(ValueError, match=r"latent_dim=16 \(asked 8\)"):
        train_row(small_dataset, "mgu_only", run, 1, 0, "cpu", 0, 1, overrides={"latent_dim": 8})
    with pytest.raises(ValueError, match="variant='mgu_only' \\(asked 'proposed'\\)"):
        train_row(small_dataset, "proposed", run, 1, 0, "cpu", 0, 1)
    with pytest.raises(ValueError, match="checkpoint kept by 'best' \\(asked 'final'\\)"):
        train_row(small_dataset, "mgu_only", run, 1, 0, "cpu", 0, 1, keep="final")
