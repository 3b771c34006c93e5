"""The motion generator: scripted user motion with exact labels (the embedded default clip)."""
