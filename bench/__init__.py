"""The physics-checked test-bench: MuJoCo probe, metrics runs, sweeps, CLI and plots."""
