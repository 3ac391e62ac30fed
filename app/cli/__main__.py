"""``python -m app.cli``: the ``motion-transfer`` command (for profiling and import timing)."""

from app.cli import main

raise SystemExit(main())
