"""The ``gridnav`` command line: a thin layer over the Python API.

Each sub-command lives in :mod:`gridnav_bullet.commands` as a module with ``register(subparsers)`` (adds
its parser and sets ``func``) and a ``run(args) -> int``. This module only dispatches and turns typed
errors into exit codes: 0 success, 1 the run did not reach its goal (or a comparison failed), 2 bad input,
130 interrupted by Ctrl-C (SIGINT), 143 terminated by SIGTERM.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from . import __version__
from .errors import BadInput

#: sub-command modules, in the order ``gridnav --help`` lists them
COMMANDS = ("run", "map", "play", "plot", "animate", "replay", "relocalize", "sweep", "diff", "params")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own usage errors are bad input too: exit 2
        self.print_usage(sys.stderr)
        sys.stderr.write(f"gridnav: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="gridnav",
        description=(
            "Navigate a two-wheeled robot through pybullet scenes under considerable localization error "
            "(Hopfield map refinement, lattice A* with precision factors, safe-tunnel control), and "
            "analyse the MCAP logs the runs write."
        ),
        epilog="Run 'gridnav COMMAND --help' for a command's options. Exit codes: 0 ok, 1 goal not reached "
        "(or logs differ), 2 bad input, 130 interrupted (Ctrl-C), 143 terminated (SIGTERM); an interrupted "
        "run finishes its log with outcome aborted.",
    )
    parser.add_argument("--version", action="version", version=f"gridnav_bullet {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"{__package__}.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__package__}.commands.{name}":
                continue  # a command that is not built yet is simply not offered
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:  # Ctrl-C while the commands are imported (seconds: plotting libraries) is quiet too
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        return int(args.func(args) or 0)
    except BadInput as exc:
        sys.stderr.write(f"gridnav: error: {exc.line()}\n")
        return 2
    except KeyboardInterrupt as exc:
        terminated = type(exc).__name__ == "Terminated"  # the runner's SIGTERM
        sys.stderr.write("gridnav: terminated\n" if terminated else "gridnav: interrupted\n")
        return 143 if terminated else 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
