"""The Dask speed benchmark refuses a run folder without a checkpoint before starting a cluster."""

import pytest

from research import dask_speed


def test_a_run_without_a_checkpoint_is_refused_with_the_fix(tmp_path, capsys):
    with pytest.raises(SystemExit):
        dask_speed.main(["--run", str(tmp_path), "--out", str(tmp_path / "speed.json")])
    err = capsys.readouterr().err
    assert "holds no trained checkpoint" in err and "mgu train" in err
    assert not (tmp_path / "speed.json").exists()
