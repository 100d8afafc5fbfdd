"""Rendered layouts for perception pre-training: new layouts, poses from a pool, matching targets."""

import numpy as np
import pytest

from kitchen_sim import constants as C
from kitchen_sim.layout_frames import render_layouts
from kitchen_sim.layout_targets import LAYOUT_NAMES


def test_frames_are_new_layouts_with_their_targets():
    images, targets = render_layouts(10)
    assert set(images) == set(C.CAMERAS) and images["top"].shape == (10, 48, 48, 3)
    assert targets.shape == (10, 14)
    pot = LAYOUT_NAMES.index("pot_x")
    assert len({round(float(v), 5) for v in targets[:, pot]}) == 10  # ten different layouts
    again, targets_again = render_layouts(4, skip=6)
    np.testing.assert_array_equal(targets_again, targets[6:])  # skip continues the same sequence
    np.testing.assert_array_equal(again["side"], images["side"][6:])


def test_arm_poses_come_from_the_pool_and_change_the_image():
    home, _ = render_layouts(3)
    posed, _ = render_layouts(3, arm_poses=np.array([[0.5, 0.3, 0.2, 1.0, 0.02]]))
    assert not np.array_equal(home["top"], posed["top"])
    with pytest.raises(ValueError, match="arm_poses"):
        render_layouts(2, arm_poses=np.zeros((3, 4)))
    with pytest.raises(ValueError, match="n >= 1"):
        render_layouts(0)


def test_layouts_are_drawn_under_the_asked_protocol_and_spread():
    from kitchen_sim.layout_frames import SEED_SKIP
    from kitchen_sim.protocols import episode_layout
    from kitchen_sim.seeds import DEMO

    _, p2 = render_layouts(5, protocol=2)
    for k, row in enumerate(p2):  # frame k is the reset of task k's first seed past SEED_SKIP
        seed = DEMO.seeds(C.TASK_NAMES[k], 1, skip=SEED_SKIP)[0]
        np.testing.assert_allclose(row[:2], episode_layout(2, seed).pot, atol=2e-3)
    _, p1 = render_layouts(5)
    assert not np.allclose(p1, p2)
    _, still = render_layouts(3, layout_spread=0.0)  # no spread: every pot on its nominal spot
    np.testing.assert_allclose(still[:, :2], np.repeat(still[:1, :2], 3, axis=0), atol=2e-3)
    with pytest.raises(ValueError, match="protocol 1's layouts only"):
        render_layouts(1, protocol=2, layout_spread=1.6)


def test_dataset_pretraining_renders_the_datasets_protocol(monkeypatch, tmp_path):
    import json

    from kitchen_sim import layout_frames

    seen = {}
    monkeypatch.setattr(layout_frames, "dataset_arm_poses", lambda data: np.zeros((1, 5)))
    monkeypatch.setattr(layout_frames, "render_layouts", lambda n, **kw: seen.update(n=n, **kw))
    monkeypatch.setattr("kitchen_sim.dataset.read_manifest", lambda root: json.loads((root / "m.json").read_text()))
    (tmp_path / "m.json").write_text(json.dumps({"protocol": 2, "image_scale": 1.5}))
    layout_frames.dataset_pretrain_fn(tmp_path)(7)
    assert seen["n"] == 7 and seen["protocol"] == 2 and seen["image_scale"] == 1.5 and seen["layout_spread"] == 1.0
