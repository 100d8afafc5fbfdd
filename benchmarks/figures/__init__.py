"""Figures and videos: the paper's plots, the study's figures, training curves, rollout videos, pictures."""
