"""Which layouts a table's cells miss: misses counted per seed from the nominal rollouts only, the
target read where the layout puts it, rank correlations and their permutation p."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kitchen_sim.protocols import episode_layout
from research.shared_misses import main, miss_counts, permutation_p, rank_correlation, target_places


def _cell(folder, outcomes: dict[tuple[str, int], bool], blanked_fail: bool = True):
    """A cell's rollouts.json: the nominal outcomes given, plus a failing blanked rollout of each."""
    folder.mkdir(parents=True)
    rollouts = [{"task": t, "seed": s, "condition": "none", "success": ok} for (t, s), ok in outcomes.items()]
    rollouts += [{"task": t, "seed": s, "condition": "blank_top", "success": not blanked_fail} for (t, s) in outcomes]
    (folder / "rollouts.json").write_text(json.dumps(rollouts))


def test_misses_counted_per_seed_from_nominal_rollouts_only(tmp_path):
    _cell(tmp_path / "proposed_seed0", {("ball_transport", 7): False, ("ball_transport", 8): True})
    _cell(tmp_path / "mgu_only_seed1", {("ball_transport", 7): False, ("ball_transport", 8): False})
    misses, n = miss_counts(tmp_path)
    assert n == 2
    assert {task: set(c) for task, c in misses.items()} == {"ball_transport": {7, 8}}
    assert misses["ball_transport"][7] == 2 and misses["ball_transport"][8] == 1


def test_an_empty_folder_is_refused_with_the_fix(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main([str(tmp_path), "--out", str(tmp_path / "out")])
    assert "give a table's cells folder" in capsys.readouterr().err


def test_rank_correlation_and_its_permutation_p():
    rng = np.random.default_rng(0)
    a = np.arange(12.0)
    assert rank_correlation(a, a ** 3) == pytest.approx(1.0)
    assert rank_correlation(a, -a) == pytest.approx(-1.0)
    assert rank_correlation(a, np.ones(12)) == 0.0
    assert rank_correlation(np.array([1.0, 2, 2, 3]), np.array([1.0, 2, 2, 3])) == pytest.approx(1.0)  # ties
    assert permutation_p(a, a, 500, rng) < 0.01
    assert permutation_p(a, np.ones(12), 500, rng) == 1.0


def test_the_target_is_read_where_the_layout_puts_it():
    seeds = [1020000, 1020001]
    places = target_places("ball_transport", seeds)
    for seed, place in zip(seeds, places, strict=True):
        assert place == pytest.approx(episode_layout(1, seed).ball, abs=0.005)
    assert not np.allclose(places[0], places[1])  # the two layouts differ: the reset really moved it
