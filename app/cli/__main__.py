"""``python -m app.cli``: the ``rl-classroom`` command."""

from app.cli import main

raise SystemExit(main())
