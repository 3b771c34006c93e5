"""``python -m bench`` is the same as ``avatar-bench``."""

from bench.cli import main

raise SystemExit(main())
