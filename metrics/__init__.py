"""Plausibility metrics: pure functions on arrays, each with its formula and unit."""
