"""Committed cells: `mgu table` resumes from what a finished (row, seed) committed, on a fresh
machine too, redoing only the cells that are missing, and refusing to replace one made another way."""

from __future__ import annotations

import json
import shutil

import pytest

import mgu_policy.training.loop
from benchmarks.cli.table import table_request
from benchmarks.protocol import rollout
from benchmarks.study.run import run_table
from kitchen_sim import TASK_NAMES
from tests.benchmarks.test_table import _args


def _counting_train(monkeypatch, fail_on=None):
    real, calls = mgu_policy.training.loop.train, []

    def train(data, variant, out, **kwargs):
        calls.append(f"{variant}_seed{kwargs['seed']}")
        if fail_on is not None and len(calls) == fail_on:
            raise KeyboardInterrupt  # the kill, mid-study
        return real(data, variant, out, **kwargs)

    monkeypatch.setattr(mgu_policy.training.loop, "train", train)
    return calls


def _rows(args):
    return json.loads(args.out.with_suffix(".json").read_text())["rows"]


def test_cells_resume_a_killed_study_and_a_fresh_machine(tmp_path, small_dataset, monkeypatch):
    args = _args(tmp_path, small_dataset)
    args.train_seeds = 2
    cells = tmp_path / "results" / "table1_cells"

    calls = _counting_train(monkeypatch, fail_on=2)
    with pytest.raises(KeyboardInterrupt):
        run_table(table_request(args), "mgu table (test)")
    assert calls == ["mgu_only_seed0", "mgu_only_seed1"] and (cells / "mgu_only_seed0" / "cell.json").is_file()
    assert not (cells / "mgu_only_seed1").exists()

    monkeypatch.undo()
    calls = _counting_train(monkeypatch)
    assert run_table(table_request(args), "mgu table (test)") == 0
    assert calls == ["mgu_only_seed1"]  # the finished cell was not redone
    first = _rows(args)
    assert first["mgu_only"]["overall"]["n"] == 10
    rollouts = json.loads((cells / "mgu_only_seed1" / "rollouts.json").read_text())
    assert len(rollouts) == 5 and "actions" not in rollouts[0]
    assert (cells / "mgu_only_seed1" / "metrics.jsonl").is_file()
    assert (cells / "mgu_only_seed0" / "best" / "model.safetensors").is_file()  # one seed's weights per row
    assert not (cells / "mgu_only_seed1" / "best").exists()

    # a fresh machine: no run folders, no rollout cache; only the committed cells
    shutil.rmtree(args.runs)
    shutil.rmtree(args.cache)

    def must_not_run(*a, **k):
        raise AssertionError("redone work")

    monkeypatch.setattr(mgu_policy.training.loop, "train", must_not_run)
    monkeypatch.setattr(rollout, "run_rollout", must_not_run)
    assert run_table(table_request(args), "mgu table (test)") == 0
    assert _rows(args)["mgu_only"]["tasks"] == first["mgu_only"]["tasks"]

    # one cell deleted: only that one is redone
    monkeypatch.undo()
    shutil.rmtree(cells / "mgu_only_seed0")
    calls = _counting_train(monkeypatch)
    assert run_table(table_request(args), "mgu table (test)") == 0
    assert calls == ["mgu_only_seed0"]


def test_the_committed_weights_make_figs_4_and_5_on_a_fresh_machine(tmp_path, small_dataset, capsys):
    from benchmarks.cli.main import main

    args = _args(tmp_path, small_dataset)
    args.variants = ["proposed", "act"]
    assert run_table(table_request(args), "mgu table (test)") == 0
    cells = tmp_path / "results" / "table1_cells"
    assert (cells / "proposed_seed0" / "best").is_dir() and not (cells / "act_seed0" / "best").exists()
    shutil.rmtree(args.runs)  # only the committed cells
    out = tmp_path / "figures"
    assert main(["plots", "--runs", str(cells), "--task", "lid_opening", "--out", str(out)]) == 0
    assert (out / "fig4_gates.png").read_bytes()[:4] == b"\x89PNG" and (out / "fig5_latents_pca.png").is_file()
    assert "skipping mgu_only: no trained model in" in capsys.readouterr().out


def test_git_keeps_every_file_a_cell_commits():
    """What `commit` writes into results/table1_cells must not be ignored by git (weights included)."""
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        pytest.skip("not a git checkout")
    names = ["cell.json", "rollouts.json", "occlusion.json", "summary.json", "metrics.jsonl", "config.json",
             "best/config.json", "best/model.safetensors"]
    paths = [f"results/table1_cells/proposed_seed7/{name}" for name in names]
    ignored = subprocess.run(["git", "check-ignore", "--no-index", *paths], cwd=root, capture_output=True, text=True)
    assert ignored.stdout.split() == []


def test_a_cell_made_another_way_is_refused_until_deleted(tmp_path, small_dataset, monkeypatch):
    args = _args(tmp_path, small_dataset)
    assert run_table(table_request(args), "mgu table (test)") == 0
    cell = tmp_path / "results" / "table1_cells" / "mgu_only_seed0" / "cell.json"
    before = cell.read_text()
    args.rollouts = 2  # another protocol: the cell's key differs
    calls = _counting_train(monkeypatch)
    with pytest.raises(ValueError, match=r"mgu_only_seed0 \(rollouts_per_task\).*own --out.*delete those folders"):
        run_table(table_request(args), "mgu table (test)")
    assert calls == [] and cell.read_text() == before  # nothing trained, the committed cell kept
    shutil.rmtree(cell.parent)
    assert run_table(table_request(args), "mgu table (test)") == 0
    assert json.loads(cell.read_text())["key"]["rollouts_per_task"] == 2 and _rows(args)["mgu_only"]["overall"]["n"] == 10


def _regenerated_elsewhere(src, dst):
    """`src` as the same `mgu demos` command writes it on another kind of CPU: one episode's
    actions differ in their last digits (so its sha256 and the dataset fingerprint differ)."""
    import h5py

    from kitchen_sim.dataset import sha256

    shutil.copytree(src, dst)
    manifest = json.loads((dst / "manifest.json").read_text())
    entry = manifest["episodes"][0]
    with h5py.File(dst / entry["file"], "r+") as f:
        f["action"][0, 0] += 1e-7
    entry["sha256"] = sha256(dst / entry["file"])
    (dst / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return dst


def test_a_cell_is_reused_on_other_bits_of_the_same_dataset_recipe_and_says_so(tmp_path, small_dataset,
                                                                              monkeypatch, capsys):
    from mgu_policy.training.data import dataset_fingerprint

    args = _args(tmp_path, small_dataset)
    assert run_table(table_request(args), "mgu table (test)") == 0
    cell = tmp_path / "results" / "table1_cells" / "mgu_only_seed0" / "cell.json"
    recorded = json.loads(cell.read_text())
    assert recorded["dataset_fingerprint"] == dataset_fingerprint(small_dataset) and "CPUs" in recorded["machine"]

    args.data = _regenerated_elsewhere(small_dataset, tmp_path / "elsewhere")
    assert dataset_fingerprint(args.data) != recorded["dataset_fingerprint"]
    shutil.rmtree(args.runs)  # a fresh machine: only the committed cells
    calls = _counting_train(monkeypatch)
    capsys.readouterr()
    assert run_table(table_request(args), "mgu table (test)") == 0
    assert calls == [] and "trained on other files of this dataset recipe" in capsys.readouterr().err

    manifest = json.loads((args.data / "manifest.json").read_text())
    manifest["action_noise_std"] = 0.03  # another recipe: recovery demonstrations
    (args.data / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match=r"mgu_only_seed0 \(dataset.action_noise_std\)"):
        run_table(table_request(args), "mgu table (test)")
    shutil.rmtree(cell.parent)
    assert run_table(table_request(args), "mgu table (test)") == 0
    assert calls == ["mgu_only_seed0"]  # redone once deleted
    assert json.loads(cell.read_text())["key"]["dataset"]["action_noise_std"] == 0.03


def test_set_reaches_every_row_that_has_the_field_and_is_part_of_the_cell_key(tmp_path, small_dataset, capsys):
    args = _args(tmp_path, small_dataset)
    args.set = ["crop_max_px=0", "lr_schedule=\"cosine\""]
    assert run_table(table_request(args), "mgu table (test)") == 0
    config = json.loads((args.runs / "mgu_only_seed0" / "config.json").read_text())
    assert config["crop_max_px"] == 0 and config["lr_schedule"] == "cosine"
    cell = tmp_path / "results" / "table1_cells" / "mgu_only_seed0" / "cell.json"
    assert json.loads(cell.read_text())["key"]["config"]["crop_max_px"] == 0
    args.set = ["crop_max_px=1", "lr_schedule=\"cosine\""]  # another recipe over the same run folders:
    with pytest.raises(ValueError, match="crop_max_px"):  # refused, naming the field, not silently reused
        run_table(table_request(args), "mgu table (test)")


def test_set_refuses_a_field_no_row_has_and_a_value_of_the_wrong_kind():
    from benchmarks.cli.table import table_overrides
    from benchmarks.study.engine import Study

    with pytest.raises(ValueError, match="no requested row .*mgu_only.* has a config field 'chunk_size'"):
        table_overrides(["chunk_size=20"], ["mgu_only"])
    with pytest.raises(ValueError, match="crop_max_px"):
        table_overrides(["crop_max_px=\"three\""], ["mgu_only"])
    fields = table_overrides(["chunk_size=20", "crop_max_px=0"], ["mgu_only", "act"])
    study = Study("data", "cpu", 0, 1, 1, "cache", overrides=fields)
    assert study.overrides_for("act")["chunk_size"] == 20 and "chunk_size" not in study.overrides_for("mgu_only")


def test_a_refused_table_leaves_the_last_config_record_alone(tmp_path, capsys):
    from benchmarks.cli.main import main

    record = tmp_path / "table1_config.json"
    record.write_text('{"command": "the last good run"}')
    code = main(["table", "--data", str(tmp_path / "data"), "--out", str(tmp_path / "table1"),
                 "--variants", "mgu_only", "--set", "chunk_size=3"])
    assert code == 2 and "no requested row (mgu_only) has a config field 'chunk_size'" in capsys.readouterr().err
    assert record.read_text() == '{"command": "the last good run"}'


def test_occlusion_rollouts_are_committed_per_cell_and_pooled_without_a_checkpoint(tmp_path, small_dataset,
                                                                                     monkeypatch, capsys):
    from benchmarks.cli.main import main
    from benchmarks.study import cells as table_cells
    from benchmarks.study import run as table_run

    conditions = ["none", "blank_top"]  # two of the eleven: the machinery, not the cost
    monkeypatch.setattr(table_cells, "occlusion_conditions", lambda: conditions)
    monkeypatch.setattr(table_run, "occlusion_conditions", lambda: conditions)
    args = _args(tmp_path, small_dataset)
    args.occlusion_rollouts = 1
    assert run_table(table_request(args), "mgu table (test)") == 0
    cell = tmp_path / "results" / "table1_cells" / "mgu_only_seed0"
    key = json.loads((cell / "cell.json").read_text())["key"]
    assert key["occlusion_rollouts"] == 1 and key["occlusion_conditions"] == conditions
    committed = json.loads((cell / "occlusion.json").read_text())
    assert sorted({(r["condition"], r["task"]) for r in committed}) == sorted(
        (c, t) for c in conditions for t in TASK_NAMES)
    assert all(len(r["gate_mean"]) == 3 and "gates" not in r for r in committed)  # top, side, hand
    none = {r["task"]: r["success"] for r in committed if r["condition"] == "none"}
    evaluated = {r["task"]: r["success"] for r in json.loads((cell / "rollouts.json").read_text())}
    assert none == evaluated  # the same seeds: "none" is the evaluation's first rollout per task

    # a fresh machine: the occlusion table comes from the committed cells alone
    shutil.rmtree(args.runs)
    shutil.rmtree(args.cache)

    def must_not_run(*a, **k):
        raise AssertionError("rolled out again")

    monkeypatch.setattr(rollout, "run_rollout", must_not_run)
    out = tmp_path / "results" / "occlusion"
    base = ["occlusion", "--cells", str(cell.parent), "--variants", "mgu_only", "proposed", "--conditions",
            *conditions, "--out", str(out)]
    assert main([*base, "--rollouts", "1"]) == 0
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["rows"]["mgu_only"]["blank_top"]["n"] == len(TASK_NAMES)
    assert record["rows"]["mgu_only"]["none"]["k"] == sum(none.values())
    assert len(record["gates"]["mgu_only"]["blank_top"]) == 3
    assert "no occlusion rollouts of proposed in" in capsys.readouterr().err  # the row not in the table
    assert main([*base, "--rollouts", "2"]) == 2
    assert "holds 1 occlusion rollout(s) of lid_opening under none, fewer than --rollouts 2" in capsys.readouterr().err


def test_without_occlusion_rollouts_a_cell_key_is_as_before(tmp_path, small_dataset):
    from benchmarks.study.cells import cell_key
    from benchmarks.study.engine import Study, Training

    study = Study(small_dataset, "cpu", 0, 1, 1, tmp_path / "cache")
    key = cell_key(study, Training("mgu_only", 0, tmp_path / "run", 1))
    assert not any(name.startswith("occlusion") for name in key)


def test_seed_zero_of_every_row_trains_before_any_seed_one(tmp_path, small_dataset, monkeypatch):
    args = _args(tmp_path, small_dataset)
    args.variants, args.train_seeds = ["mgu_only", "mgu_recon"], 2
    calls = _counting_train(monkeypatch, fail_on=3)
    with pytest.raises(KeyboardInterrupt):
        run_table(table_request(args), "mgu table (test)")
    assert calls == ["mgu_only_seed0", "mgu_recon_seed0", "mgu_only_seed1"]


def test_a_second_table_on_the_same_cells_is_refused(tmp_path, small_dataset, monkeypatch):
    from kitchen_sim.lock import LockedError, folder_lock

    args = _args(tmp_path, small_dataset)
    cells = tmp_path / "results" / "table1_cells"
    calls = _counting_train(monkeypatch)
    with folder_lock(cells, "mgu table --cells (the first table)"):
        with pytest.raises(LockedError, match=r"the first table"):
            run_table(table_request(args), "mgu table (test)")  # its own --runs, the same cells folder
    assert calls == [] and not (cells / "mgu_only_seed0").exists()


def test_a_cell_made_before_a_config_field_existed_is_reused_at_that_fields_default(tmp_path, small_dataset,
                                                                                    monkeypatch):
    """The committed Table I was made before the aiming study's options existed: its cells are
    still this recipe's (each new field defaults to what was trained); a recorded value that is
    not the default is another recipe still."""
    args = _args(tmp_path, small_dataset)
    assert run_table(table_request(args), "mgu table (test)") == 0
    cell = tmp_path / "results" / "table1_cells" / "mgu_only_seed0" / "cell.json"
    record = json.loads(cell.read_text())
    for added_later in ("action_baseline", "sample_latents", "encoder"):
        del record["key"]["config"][added_later]
    cell.write_text(json.dumps(record))
    monkeypatch.setattr(mgu_policy.training.loop, "train", lambda *a, **k: pytest.fail("redid a committed cell"))
    assert run_table(table_request(args), "mgu table (test)") == 0

    record["key"]["config"]["crop_max_px"] = 0  # recorded, and not what would be trained now
    cell.write_text(json.dumps(record))
    with pytest.raises(ValueError, match=r"config\.crop_max_px"):
        run_table(table_request(args), "mgu table (test)")
