"""``gridnav plot LOG [LOG ...] -o DIR``: PNG figures of run logs (paths, tunnels, trajectories, errors)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

#: endings of an image file: ``-o`` names a folder, and one of these is a mistake
IMAGE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".gif", ".tif", ".tiff")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plot",
        help="draw a run log: map, planned and replanned paths, safe circles, trajectories, errors",
        description=(
            "Write two PNGs per log into DIR: <log>.trajectory.png (the map, the planned path(s) with their "
            "safe circles, the true and estimated trajectories and any new obstacle, like the paper's Fig. 7 "
            "and 8) and <log>.localization_error.png (position and heading error over time). Exit 2 when a "
            "file is not a gridnav log or a figure exists (use --overwrite)."
        ),
        epilog="examples:\n  gridnav plot logs/scene2/seed0-paper-*.mcap -o figures/\n"
        "  gridnav run scene2 --out scene2.mcap && gridnav plot scene2.mcap -o figures/\n"
        "(gridnav run writes logs/<scene>/seed<N>-<stack>-<UTC time>.mcap unless --out names the file)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "logs", nargs="+", type=Path, metavar="LOG", help="MCAP log file(s) written by gridnav run"
    )
    p.add_argument(
        "-o",
        "--out",
        type=Path,
        default=Path("."),
        metavar="DIR",
        help="output folder, created when missing (default: .); a name ending in an image suffix is refused",
    )
    p.add_argument("--overwrite", action="store_true", help="replace figures that exist")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..analysis.plots import plot_run, run_figure_paths
    from ..errors import BadInput
    from ..recording import read
    from ._output import make_folder, prepare_file

    if args.out.suffix.lower() in IMAGE_SUFFIXES and not args.out.is_dir():
        raise BadInput(
            "-o",
            None,
            f"{args.out}: give a folder, not an image file: each log makes two PNGs in it "
            "(<log>.trajectory.png, <log>.localization_error.png), e.g. -o figures/",
        )
    make_folder(args.out, "-o")
    for path in args.logs:
        for png in run_figure_paths(path, args.out):
            prepare_file(png, "-o", overwrite=args.overwrite)
    for path in args.logs:
        log = read(path)
        for warning in log.warnings:
            sys.stderr.write(f"gridnav: warning: {warning}\n")
        for png in plot_run(log, args.out):
            print(png)
    return 0
