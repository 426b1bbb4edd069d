"""``gridnav animate LOG -o FILE.gif [--fps N] [--speed X] [--max-frames N]``: a top-down replay of a run
log."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..analysis.animate import DEFAULT_FPS, DEFAULT_MAX_FRAMES, DEFAULT_SPEED


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "animate",
        help="render a run log as an animated GIF (or MP4 with ffmpeg)",
        description=(
            "Replay a run from its log, seen from above: the robot's footprint (true and estimated), the "
            "lidar points (drawn from the estimate), the particles, the active plan and safe circles, and "
            "new obstacles as they appear, with the start and the goal marked. Writes a GIF, or an MP4 when "
            "FILE ends in .mp4 and ffmpeg is on PATH. The video runs at --fps frames per second (default "
            f"{DEFAULT_FPS:g}), each frame --speed / --fps simulated seconds after the last (default "
            f"{DEFAULT_SPEED / DEFAULT_FPS:g} s); a run that would need more than --max-frames frames "
            f"(default {DEFAULT_MAX_FRAMES}) is sampled more sparsely and plays faster. A progress bar goes to "
            "stderr when it is a terminal. The output path is checked before rendering."
        ),
        epilog="examples:\n  gridnav run scene2 --out scene2.mcap\n  gridnav animate scene2.mcap -o scene2.gif\n"
        "  gridnav animate scene2.mcap -o scene2.gif --fps 15 --speed 4\n"
        "(gridnav run writes logs/<scene>/seed<N>-<stack>-<UTC time>.mcap unless --out names the file)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("log", type=Path, metavar="LOG", help="MCAP log file written by gridnav run")
    p.add_argument("-o", "--out", type=Path, required=True, metavar="FILE", help="output .gif or .mp4")
    p.add_argument(
        "--fps", type=float, default=DEFAULT_FPS, help=f"frames per second (default {DEFAULT_FPS:g})"
    )
    p.add_argument(
        "--speed",
        type=float,
        default=DEFAULT_SPEED,
        help=f"simulated seconds per second of video (default {DEFAULT_SPEED:g})",
    )
    p.add_argument(
        "--max-frames",
        type=int,
        default=DEFAULT_MAX_FRAMES,
        help=f"at most this many frames; longer runs skip frames (default {DEFAULT_MAX_FRAMES})",
    )
    p.add_argument("--overwrite", action="store_true", help="replace FILE if it exists")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..analysis.animate import animate_run, default_progress
    from ..recording import read
    from ._output import prepare_file

    prepare_file(args.out, "-o", overwrite=args.overwrite)
    log = read(args.log)
    for warning in log.warnings:
        sys.stderr.write(f"gridnav: warning: {warning}\n")
    frames = animate_run(
        log,
        args.out,
        fps=args.fps,
        speed=args.speed,
        max_frames=args.max_frames,
        progress=default_progress(),
    )
    print(f"{args.out}: {frames} frames")
    return 0
