"""research.protocol2_report: rates from the result files, demonstrations per task from the committed cells."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from research.protocol2_report import main, report

TASKS = ("lid_opening", "ball_transport")


def _summary(k: int, n: int) -> dict:
    return {"tasks": {t: {"k": k, "n": n, "rate": k / n} for t in TASKS},
            "overall": {"k": 2 * k, "n": 2 * n, "rate": k / n}}


def _result(command: str, k: int, n: int = 20, protocol: str = "2.0") -> dict:
    return {"command": command, "protocol_version": protocol, "summary": _summary(k, n)}


def _write(path: Path, body: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(body))


def _results(tmp_path: Path, data: str = "data/absent") -> Path:
    root = tmp_path / "protocol2"
    _write(root / "blind.json", _result("mgu eval --blind", 1))
    _write(root / "expert.json", _result("mgu eval --expert", 20))
    table = {"command": f"mgu table --protocol 2 --data {data} --variants proposed --out x",
             "protocol_version": "2.0",
             "rows": {"proposed": {"overall": {"rate": 0.45, "n": 40}, "train_seeds": 1},
                      "blind": {"overall": {"rate": 0.0, "n": 40}, "train_seeds": 0}}}
    _write(root / "table144.json", table)
    _write(root / "table144_config.json", {"ignored": True})
    split = {t: {"train": 140, "val": 4} for t in TASKS}
    _write(root / "table144_cells" / "proposed_seed0" / "cell.json",
           {"key": {"dataset": {"episodes_per_task": split}}})
    return root


def test_rows_and_floors_from_the_result_files(tmp_path):
    body = report(_results(tmp_path))
    assert body["blind_floor"]["overall"] == pytest.approx(0.05)
    assert body["expert"]["per_task"] == {t: 1.0 for t in TASKS}
    assert set(body["rows"]) == {"table144/proposed"}  # the table's floors are not learned rows
    row = body["rows"]["table144/proposed"]
    assert row == {"overall": 0.45, "rollouts": 40, "train_seeds": 1, "demos_per_task": 144}


def test_demonstrations_per_task_without_the_dataset_on_disk(tmp_path):
    """The committed cells give the dataset's size: a fresh machine writes the same file."""
    root = _results(tmp_path, data=str(tmp_path / "no_such_data"))
    assert report(root)["rows"]["table144/proposed"]["demos_per_task"] == 144


def test_dataset_manifest_when_the_table_has_no_cells(tmp_path):
    data = tmp_path / "data"
    _write(data / "manifest.json", {"episodes": [{"task": t} for t in TASKS for _ in range(36)]})
    root = _results(tmp_path, data=str(data))
    for cell in (root / "table144_cells").rglob("cell.json"):
        cell.unlink()
    assert report(root)["rows"]["table144/proposed"]["demos_per_task"] == 36


def test_refuses_another_protocol_and_the_tuning_seeds(tmp_path, capsys):
    root = _results(tmp_path)
    _write(root / "blind.json", _result("mgu eval --blind", 1, protocol="1.0"))
    with pytest.raises(ValueError, match="protocol 1.0"):
        report(root)
    _write(root / "blind.json", _result("mgu eval --blind --seed-range tuning", 1))
    with pytest.raises(SystemExit):
        main(["--results", str(root), "--out", str(tmp_path / "out.json")])
    assert "tuning seeds" in capsys.readouterr().err
    assert not (tmp_path / "out.json").exists()
