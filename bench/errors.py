"""Errors of the bench (probe, CLI, sweeps)."""


class BenchError(Exception):
    """A bench run cannot proceed; the message says which input and why."""
