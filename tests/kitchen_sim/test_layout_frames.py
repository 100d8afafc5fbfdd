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
