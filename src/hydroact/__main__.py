"""``python -m hydroact``: the hydroact command."""

from .cli import main

raise SystemExit(main())
