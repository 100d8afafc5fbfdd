"""Visual domain randomisation: camera poses, light, colours and distractors, for rendering only."""

from kitchen_sim.visual.perturbation import CameraOffset, Distractor, LightChange, VisualPerturbation
from kitchen_sim.visual.ranges import VisualRanges
from kitchen_sim.visual.views import ViewRenderer

__all__ = ["CameraOffset", "Distractor", "LightChange", "ViewRenderer", "VisualPerturbation", "VisualRanges"]
