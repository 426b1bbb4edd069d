"""``gridnav relocalize LOG [--localizer NAME] [--set localizer.KEY=VALUE ...] [--seed N] [--json]``:
replay a run's odometry and scans through a localizer, without physics, and compare its error."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._output import add_overrides


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "relocalize",
        help="replay a log's odometry and scans through a localizer and compare the error",
        description=(
            "Replay the logged wheel odometry (/odom) and scans (/scan) through a localizer in the runner's "
            "call order, starting from the logged true start and the first refined map (later /map/updated "
            "grids at their times), with the run's localizer RNG. Prints the replayed localizer's error "
            "against the logged true pose (RMS, 95th percentile, max; position and heading) next to the "
            "error the run recorded, and whether the replay reproduced the recorded estimates bit for bit. "
            "The trajectory is the run's: another localizer is judged on the same data, open loop. Exit 2 "
            "when the file is not a usable gridnav log."
        ),
        epilog="examples:\n  gridnav run scene1 --out scene1.mcap\n  gridnav relocalize scene1.mcap\n"
        "  gridnav relocalize LOG --set localizer.particles=500 --set localizer.model=likelihood_field\n"
        "  gridnav relocalize LOG --localizer odometry --json\n"
        "(gridnav run writes logs/<scene>/seed<N>-<stack>-<UTC time>.mcap unless --out names the file)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("log", type=Path, metavar="LOG", help="MCAP log written by gridnav run")
    p.add_argument("--localizer", default=None, metavar="NAME", help="localizer type (default: the run's)")
    add_overrides(
        p,
        "override a localizer parameter, e.g. --set localizer.particles=500 (repeatable)",
    )
    p.add_argument("--seed", type=int, default=None, help="localizer seed (default: the run's)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .. import registry
    from ..errors import BadInput
    from ..offline.relocalize import relocalize
    from ..recording import read

    if args.seed is not None and args.seed < 0:
        raise BadInput("--seed", None, "must be >= 0")
    if args.localizer is not None:
        registry.factory("localizer", args.localizer, source="--localizer")  # a typo blames --localizer
    log = read(args.log)
    for warning in log.warnings:
        sys.stderr.write(f"gridnav: warning: {warning}\n")
    result = relocalize(log, localizer=args.localizer, overrides=args.overrides, seed=args.seed)
    if args.json:
        import json

        print(json.dumps(result.as_dict(), indent=2, default=str))
        return 0
    print(f"{result.log}: localizer {result.localizer}, seed {result.seed}")
    print(result.table())
    same = "yes" if result.identical else "no"
    doc = result.as_dict()
    print(
        f"replayed claimed position std p95 {doc['replayed_std_p95']:.3f} m, max {doc['replayed_std_max']:.3f} m; "
        f"lost steps {doc['lost_steps']}; identical to the recorded estimates: {same}"
    )
    return 0
