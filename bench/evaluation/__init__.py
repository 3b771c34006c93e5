"""Evaluation: probe both rooms and compute the metrics of one run; study metrics."""
