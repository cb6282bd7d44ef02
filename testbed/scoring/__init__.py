"""Scoring a run against ground truth: the truth a run is scored against and the metrics."""
