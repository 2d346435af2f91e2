"""Synthetic scenes with ground truth: a model vessel with targets, seen by one camera."""
