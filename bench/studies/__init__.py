"""Studies over many runs: sweeps, corpus, score, gates, tuning."""
