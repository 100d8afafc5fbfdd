"""Demonstrations on wider layouts (`mgu demos --layout-spread`): the benchmark's layouts unchanged
at spread 1, the objects' offsets scaled and nothing else, one spread per dataset, recorded."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim.dataset import read_manifest, sha256, write_episode
from kitchen_sim.generate import generate
from kitchen_sim.layout import NOMINAL, sample_layout
from kitchen_sim.recording import record_episode
from kitchen_sim.rerender import rerender
from kitchen_sim.seeds import DEMO
from kitchen_sim.validation import validate
from kitchen_sim.visual import VisualRanges


def _offsets(layout):
    return np.array([np.subtract(getattr(layout, n), NOMINAL[n]) for n in ("pot", "pan", "plate", "ball")])


def test_spread_scales_the_objects_offsets_and_nothing_else():
    one, two = (sample_layout(np.random.default_rng(7), s) for s in (1.0, 2.0))
    assert sample_layout(np.random.default_rng(7)) == one  # the default is spread 1
    assert np.allclose(_offsets(two), 2 * _offsets(one))
    assert two.lid_a_offset == one.lid_a_offset and two.lid_b_offset == one.lid_b_offset and two.yaws == one.yaws
    assert np.allclose(_offsets(sample_layout(np.random.default_rng(7), 0.0)), 0)


@pytest.mark.parametrize("bad", [-0.5, 2.5, float("nan")])
def test_a_spread_outside_its_range_is_refused(bad, env_pool):
    with pytest.raises(ValueError, match="layout spread must be from 0 to 2"):
        env_pool.get("ball_transport").reset(seed=1, options={"layout_spread": bad})


def test_spread_one_records_the_benchmark_episode_byte_for_byte(tmp_path, env_pool):
    seed = DEMO.first("ball_transport")
    default = write_episode(tmp_path / "a", record_episode("ball_transport", seed, envs=env_pool))
    one = write_episode(tmp_path / "b", record_episode("ball_transport", seed, envs=env_pool, layout_spread=1.0))
    assert sha256(default) == sha256(one)
    with h5py.File(one) as f:
        assert "layout_spread" not in f.attrs


def test_a_wide_dataset_records_its_spread_validates_and_keeps_it(tmp_path):
    data = tmp_path / "wide"
    summary = generate(data, per_task=2, val_per_task=1, tasks=["ball_transport"], workers=1, progress=False,
                       layout_spread=1.6)
    assert summary["layout_spread"] == 1.6 and summary["episodes"] == 2
    assert validate(data) == {} and read_manifest(data)["layout_spread"] == 1.6
    with h5py.File(next(data.glob("*/episode_*.hdf5"))) as f:
        assert f.attrs["layout_spread"] == 1.6
    with pytest.raises(ValueError, match="recorded with noise 0.0 rad, layout spread 1.6, not noise 0.0 rad;"):
        generate(data, per_task=2, val_per_task=1, tasks=["ball_transport"], workers=1, progress=False)
    copies = tmp_path / "copies"
    rerender(data, copies, VisualRanges(), copies=1, workers=1, progress=False)
    assert read_manifest(copies)["layout_spread"] == 1.6  # a re-rendered copy keeps how it was recorded


@pytest.mark.parametrize("bad", ["-1", "nan", "3", "wide"])
def test_the_command_line_refuses_a_bad_spread(bad, tmp_path, capsys):
    from benchmarks.cli.main import main

    with pytest.raises(SystemExit) as exit_:
        main(["demos", "--out", str(tmp_path / "d"), "--layout-spread", bad])
    assert exit_.value.code == 2 and "--layout-spread" in capsys.readouterr().err
