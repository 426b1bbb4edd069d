"""``gridnav replay LOG [--set KIND.KEY=VALUE ...] [--seed N] [--json]``: run the navigation stack on a log's
recorded odometry and scans (open loop, no simulator) and compare its commands, estimates, events and
decision with the logged ones."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._output import add_overrides


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "replay",
        help="run the stack on a log's odometry and scans and compare it with the log",
        description=(
            "Rebuild the run's stack (localizer, planner, controller, refiner; the log's scene and seed) as "
            "a Navigator, without the simulator, and feed it the logged wheel odometry (/odom), scans "
            "(/scan) and true poses (only the noisy error models look at them) in the runner's order. "
            "Compares what it does with the log: the commands (/cmd_vel), the estimates (/pose/estimate and "
            "its covariance), the stack's events and its decision, each bit for bit, and names the first "
            "difference of each. With the run's code the replay is identical: a difference means the code or "
            "a default changed since the run. With --set it shows what another component would have done "
            "on the same data; the trajectory stays the run's (open loop). Exit 0 identical, 1 different, "
            "2 when the file is not a usable gridnav log or an override is bad."
        ),
        epilog="examples:\n  gridnav run scene1 --out scene1.mcap\n  gridnav replay scene1.mcap\n"
        "  gridnav replay LOG --set controller.type=robust_tunnel\n"
        "  gridnav replay LOG --set localizer.type=ekf --json\n"
        "(gridnav run writes logs/<scene>/seed<N>-<stack>-<UTC time>.mcap unless --out names the file)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("log", type=Path, metavar="LOG", help="MCAP log written by gridnav run")
    add_overrides(
        p,
        "override a component's entry, e.g. --set planner.precisions=[1.0] (repeatable; localizer, "
        "planner, controller and refiner entries and the recovery list, e.g. recovery.clear_map=false)",
    )
    p.add_argument("--seed", type=int, default=None, help="the components' seed (default: the run's)")
    p.add_argument("--json", action="store_true", help="print the comparison as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..errors import BadInput
    from ..offline.replay import replay_log
    from ..recording import read

    if args.seed is not None and args.seed < 0:
        raise BadInput("--seed", None, "must be >= 0")
    log = read(args.log)
    for warning in log.warnings:
        sys.stderr.write(f"gridnav: warning: {warning}\n")
    report = replay_log(log, overrides=args.overrides, seed=args.seed)
    if args.json:
        import json

        print(json.dumps(report.as_dict(), indent=2, default=str))
    else:
        print("\n".join(report.lines()))
    return 0 if report.identical else 1
