"""`mgu report`: the curves of a tiny trained run as a figure, its last epoch as a table."""

from __future__ import annotations

import json

import pytest

from benchmarks.cli.main import main
from benchmarks.figures.training_curves import PANELS, last_epoch_table, read_metrics
from mgu_policy.training.loop import train
from tests.mgu_policy.synthetic import SMALL_ARCH, write_dataset


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    data = write_dataset(root / "data")
    train(data, "proposed", root / "run", epochs=2, overrides=SMALL_ARCH, progress=False)
    return root / "run"


def test_report_writes_the_figure_and_prints_the_last_epoch(tiny_run, tmp_path, capsys):
    out = tmp_path / "figs" / "curves.png"
    assert main(["report", "--run", str(tiny_run), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "figs" / "curves_config.json").read_text())["args"]["run"] == str(tiny_run)
    printed = capsys.readouterr().out
    assert "| metric (epoch 2) | value |" in printed
    for key in ("kl_raw_median", "kl_below_alpha_fraction", "view_var_median",
                "grad_norm_encoder_kl", "val_rmse_waist", "val_rmse_finger"):
        assert f"| {key} |" in printed, key


def test_report_defaults_to_a_figure_in_the_run(tiny_run, capsys):
    assert main(["report", "--run", str(tiny_run)]) == 0
    assert (tiny_run / "report.png").is_file()
    assert f"wrote {tiny_run / 'report.png'}" in capsys.readouterr().out


def test_every_recorded_diagnostic_has_a_panel(tiny_run):
    record = read_metrics(tiny_run)[-1]
    keys = {k for _, (_, _, ks, _) in PANELS for k in ks}
    prefixes = tuple(p for _, (_, _, _, p) in PANELS if p)
    diagnostics = {k for k in record if not k.startswith(("train_", "epoch"))
                   and not (k.startswith("val_") and not k.startswith("val_rmse_"))}
    assert all(k in keys or k.startswith(prefixes) for k in diagnostics), diagnostics
    assert last_epoch_table([record]).count("\n") >= len(diagnostics) + 1


def test_a_folder_without_metrics_is_one_error_line(tmp_path, capsys):
    assert main(["report", "--run", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert "no metrics.jsonl in" in err and "mgu train --out RUN" in err
    assert not (tmp_path / "nothing").exists()


def test_checkpoint_diagnostics_repeat_the_last_epochs_validation(tiny_run, tmp_path):
    from research.checkpoint_diagnostics import main as diagnostics_main

    out = tmp_path / "diag.json"
    diagnostics_main([str(tiny_run), "--data", str(tiny_run.parent / "data"), "--which", "last",
                      "--out", str(out)])
    values = json.loads(out.read_text())
    last = read_metrics(tiny_run)[-1]
    for key in ("loss", "action", "view_gap_median", "view_gap_relative_median", "rmse_waist"):
        assert values[key] == pytest.approx(last[f"val_{key}"], rel=1e-5), key
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        diagnostics_main([str(tmp_path), "--data", str(tiny_run.parent / "data"), "--out", str(out)])
