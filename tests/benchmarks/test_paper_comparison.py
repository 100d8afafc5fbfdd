"""The paper's Table I beside the project's tables: one column per study report, the readings
counted, a missing row a dash, and bad input refused with the fix."""

from __future__ import annotations

import json

import pytest

from research.paper_comparison import compare, main, parse_table


def _report(path, rows: dict[str, tuple[int, int]], readings: dict[str, str]):
    """A minimal study report: rows {variant: (k, seeds)} of 100 rollouts a seed; readings {variant: reading}."""
    record = {"rows": {v: {"seeds": list(range(s)), "overall": {"k": k, "n": 100 * s, "rate": k / (100 * s),
                                                                  "wilson95": [0.0, 1.0]}}
                       for v, (k, s) in rows.items()},
              "comparisons": {v: {"difference": -0.1, "low": -0.2, "high": 0.0, "p_value": 0.04,
                                  "paper_reading": r} for v, r in readings.items()}}
    path.write_text(json.dumps(record))
    return path


def test_columns_readings_and_dashes(tmp_path):
    first = _report(tmp_path / "a.json", {"proposed": (150, 3), "act": (100, 3), "mgu_only": (140, 3)},
                    {"act": "reproduced", "mgu_only": "not reproduced: equal within ±10"})
    second = _report(tmp_path / "b.json", {"proposed": (240, 3), "concat_kl": (82, 1)},
                     {"concat_kl": "not settled"})
    record = compare([("recipe", first), ("aim", second)])
    assert record["paper"]["proposed"] == {"k": 42, "n": 50}
    assert record["tables"]["recipe"]["readings"] == {"not reproduced": 1, "reproduced": 1}
    assert record["tables"]["aim"]["readings"] == {"not settled": 1}
    assert "act" not in record["tables"]["aim"]["rows"]
    assert record["tables"]["aim"]["rows"]["concat_kl"]["seeds"] == 1
    assert "reading" not in record["tables"]["aim"]["rows"]["proposed"]  # the reference has none

    out = tmp_path / "out" / "comparison"
    main(["--tables", f"recipe={first}", f"aim={second}", "--out", str(out)])
    text = out.with_suffix(".md").read_text()
    act_line = next(line for line in text.splitlines() if line.startswith("| ACT"))
    assert act_line.endswith("| – |") and "reproduced" in act_line
    assert "82 % (82/100, 1 seed);" in text
    assert json.loads(out.with_suffix(".json").read_text())["tables"]["recipe"]["rows"]["act"]["k"] == 100


def test_bad_input_is_refused_with_the_fix(tmp_path, capsys):
    with pytest.raises(Exception, match="NAME=FILE"):
        parse_table("results/study_results.json")
    with pytest.raises(SystemExit):
        main(["--tables", f"x={tmp_path / 'missing.json'}", "--out", str(tmp_path / "o")])
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "cut.json").write_text('{"rows": {')
    with pytest.raises(SystemExit):
        main(["--tables", f"x={tmp_path / 'cut.json'}", "--out", str(tmp_path / "o")])
    assert "is not JSON" in capsys.readouterr().err
    table = _report(tmp_path / "t.json", {"proposed": (1, 1)}, {})
    with pytest.raises(SystemExit):
        main(["--tables", f"x={table}", f"x={table}", "--out", str(tmp_path / "o")])
    assert "share a name" in capsys.readouterr().err
    assert not (tmp_path / "o.md").exists()
