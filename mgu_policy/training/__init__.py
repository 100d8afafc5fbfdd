"""Training: episode data, augmentation, the loop and its exact resume, schedules, weighting, pre-training."""
