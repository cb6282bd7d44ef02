"""Figures and video of runs, sweeps and ground truth."""
