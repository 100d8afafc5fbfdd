"""The encoder-alone localisation reference: a short run reads the layout better than knowing nothing."""

import json

from research import encoder_alone


def test_a_short_run_beats_knowing_nothing_in_the_top_view(tmp_path, monkeypatch):
    monkeypatch.setattr(encoder_alone, "HELD_OUT", 60)
    assert encoder_alone.main(["--train", "120", "--steps", "150", "--out", str(tmp_path / "e")]) == 0
    run = json.loads((tmp_path / "e.json").read_text())["runs"][0]
    assert run["train_layouts"] == 120 and set(run["held_out_cm"]) == {"top", "side", "hand"}
    assert run["median_cm"]["top"] < 1.2  # knowing nothing: ~1.44 cm on +-2.5 cm layouts
    assert "| 120 | top |" in (tmp_path / "e.md").read_text()
