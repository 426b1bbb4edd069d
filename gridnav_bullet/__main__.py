"""``python -m gridnav_bullet``: the ``gridnav`` command line."""

from .cli import main

raise SystemExit(main())
