"""Export to LeRobot: the episode files as a LeRobotDataset v3.0 (`mgu convert --to lerobot`)."""

from kitchen_sim.lerobot.conversion import convert

__all__ = ["convert"]
