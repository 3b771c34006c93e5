"""CLI commands: one module per ``avatar-bench`` sub-command (``HELP``, ``add_arguments``, ``run``)."""
