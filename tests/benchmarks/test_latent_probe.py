"""The latent read-out probe: its regression against a brute-force leave-one-out fit, its null on noise,
what it records from one expert episode, and its input checks."""

import numpy as np
import pytest

from kitchen_sim.env import EnvPool
from kitchen_sim.scene import SceneIndex
from kitchen_sim.seeds import TUNING
from kitchen_sim.visual import ViewRenderer
from mgu_policy.variants import build_policy, make_config
from research import latent_probe


def brute_force_r2(x, y, groups, alpha):
    """Refit without each episode in turn: group dummies free, ridge on the scaled features."""
    x, y, labels = np.asarray(x, float), np.asarray(y, float), np.asarray(groups)
    scale = latent_probe.centred_per_group(x, groups).std(axis=0)
    names = list(dict.fromkeys(groups))
    design = np.hstack([(labels[:, None] == np.array(names)[None]).astype(float), x / scale])
    penalty = np.diag([0.0] * len(names) + [alpha] * x.shape[1])
    errors, baseline = [], []
    for i in range(len(y)):
        keep = np.arange(len(y)) != i
        a = design[keep]
        coef = np.linalg.solve(a.T @ a + penalty, a.T @ y[keep])
        errors.append(y[i] - design[i] @ coef)
        baseline.append(y[i] - y[keep][labels[keep] == labels[i]].mean())
    return 1 - np.sum(np.square(errors)) / np.sum(np.square(baseline))


@pytest.mark.parametrize("features", [6, 40])  # the primal form, and the dual one (more features than episodes)
def test_the_closed_form_is_the_leave_one_out_fit(features):
    rng = np.random.default_rng(1)
    x = rng.normal(size=(30, features))
    groups = ["a", "b", "c"] * 10
    y = x[:, 0] + rng.normal(size=30) + np.array([{"a": 4, "b": -2, "c": 0}[g] for g in groups])
    r2, _ = latent_probe.ridge_loo_r2(x, y, groups, alphas=(3.0,))
    assert r2 == pytest.approx(brute_force_r2(x, y, groups, 3.0), abs=1e-3)


def test_a_linear_signal_reads_out_and_noise_or_task_offsets_do_not():
    rng = np.random.default_rng(0)
    groups = [t for t in "abcde" for _ in range(20)]
    x = rng.normal(size=(100, 16))
    offsets = np.array([{"a": 5, "b": -3, "c": 1, "d": 0, "e": 2}[g] for g in groups])
    assert latent_probe.ridge_loo_r2(x, x[:, 3] + 0.05 * rng.normal(size=100) + offsets, groups)[0] > 0.95
    assert latent_probe.ridge_loo_r2(x, rng.normal(size=100) + offsets, groups)[0] < 0.05
    # features that only say which task it is explain nothing beyond the task's own intercept
    assert latent_probe.ridge_loo_r2(offsets[:, None] + 0.0 * x[:, :1], rng.normal(size=100) + offsets,
                                     groups)[0] < 0.05


def test_bad_groups_or_constant_targets_are_refused():
    with pytest.raises(ValueError, match="at least two episodes"):
        latent_probe.ridge_loo_r2(np.ones((3, 2)), [1.0, 2.0, 3.0], ["a", "a", "b"])
    with pytest.raises(ValueError, match="does not vary"):
        latent_probe.ridge_loo_r2(np.eye(4), [1.0, 1.0, 2.0, 2.0], ["a", "a", "b", "b"])


def test_one_episode_records_every_readout_at_step_0_and_at_the_close():
    policy = build_policy(make_config("proposed")).eval()
    views = ViewRenderer()
    try:
        with EnvPool() as envs:
            seed = TUNING.seeds("lid_opening", 1, skip=latent_probe.SEED_SKIP)[0]
            row = latent_probe.episode_features(policy, views, SceneIndex.build(views.model), "lid_opening",
                                                seed, envs)
    finally:
        views.close()
    feats = row["features"]
    assert {f"{cam}@{m}" for cam in ("top", "side", "hand") for m in ("step0", "close")} <= set(feats)
    assert len(feats["hand@close"]) == 16 and len(feats["hidden@close"]) == 64
    assert len(feats["policy_waist@close"]) == 1 and row["close_step"] > 0
    assert feats["top@step0"] != feats["top@close"]
    assert all(np.isfinite(row[t]) for t in latent_probe.TARGETS)
    assert row["pixels"]["top pixels@step0"].shape == (48 * 48 * 3,)


@pytest.mark.parametrize("args, message", [
    ([], "holds no trained checkpoint"),
    (["--seeds", "2"], "--seeds must be at least"),
])
def test_bad_input_is_refused_with_the_problem_named(tmp_path, capsys, args, message):
    run = tmp_path / "run"
    run.mkdir()
    if "--seeds" in args:
        (run / "best").mkdir()
    with pytest.raises(SystemExit):
        latent_probe.main([str(run), "--out", str(tmp_path / "p"), *args])
    assert message in capsys.readouterr().err
