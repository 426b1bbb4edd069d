"""Sub-commands of ``gridnav``: one module each, with ``register(subparsers)`` and ``run(args) -> int``."""
