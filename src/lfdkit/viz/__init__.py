"""Plots: skill graphs, segmentation timelines."""
