"""``python -m bench`` is the same as ``avatar-bench``."""

from .cli import main

raise SystemExit(main())
