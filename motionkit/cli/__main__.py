"""``python -m motionkit.cli``: the same as the ``motionkit`` command."""

from motionkit.cli import main

raise SystemExit(main())
