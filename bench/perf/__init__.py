"""Performance measurements behind ``avatar-bench perf``: adapter latency per stage, mapping timing."""
