"""``python -m wgraster`` is the ``wgraster`` command."""

from .cli import main

raise SystemExit(main())
