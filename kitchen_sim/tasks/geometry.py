"""Heights and regions derived from the kitchen's dimensions that tasks and experts need."""

from __future__ import annotations

import numpy as np

from kitchen_sim.dimensions import LID, PAN, SINK

LID_REST_Z = LID["half_thick"]  # lid body origin when flat on the counter
KNOB_TOP = LID["half_thick"] + 2 * LID["knob_half"]  # knob top above the lid's origin
KNOB_GRASP_BELOW_TOP = 0.007  # tool point this far below the knob's top
PAN_RIM_Z = PAN["height"]
SINK_FLOOR_Z = -SINK["depth"]
SINK_CENTER = np.array([sum(SINK["x"]) / 2, sum(SINK["y"]) / 2])
SINK_HALF = np.array([(SINK["x"][1] - SINK["x"][0]) / 2, (SINK["y"][1] - SINK["y"][0]) / 2])


def inside_sink(xy: np.ndarray, margin: float) -> bool:
    """Whether point `xy` lies inside the sink basin, at least `margin` from its walls."""
    return bool(np.all(np.abs(np.asarray(xy[:2]) - SINK_CENTER) <= SINK_HALF - margin))


def planar_distance(a: np.ndarray, b) -> float:
    return float(np.linalg.norm(np.asarray(a)[:2] - np.asarray(b)[:2]))
