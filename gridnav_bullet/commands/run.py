"""``gridnav run [SCENE] [--seed N] [--gui] [--out DIR] [--set key=value ...] [--live [HOST:]PORT] [--rate R]``:
run one scene."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .. import paths
from ..recording import live
from ._output import add_overrides


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="run a scene in pybullet and write its MCAP log",
        description=(
            "Run one scene: the robot drives from the scene's start to its goal with the scene's stack "
            "(refiner, planner, controller, localizer), and every message goes to an MCAP log. Prints one "
            "line with the outcome and the key metrics. Exit 0 when the goal was reached, 1 when not, 2 on "
            "bad input, 130 after Ctrl-C and 143 after SIGTERM (the log is then finished with outcome "
            "aborted, and its path printed on stderr)."
        ),
        epilog="examples:\n  gridnav run\n  gridnav run scene2 --set stack=paper --seed 3\n  gridnav run office:7\n"
        "  gridnav run scenes/scene1.yaml --set planner.type=grid_astar --set localizer.type=noisy "
        "--set localizer.level=0.1",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "scene",
        nargs="?",
        default=str(paths.DEFAULT_SCENE),
        help="scene YAML, a name from scenes/, office:<seed> or field:<seed> for a generated office or field, barn:<N> for BARN Challenge world N, real:<map>:<k> for pair k on a shared real map (default: scene1)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="run seed (default: the scene's); every random stream derives from it",
    )
    p.add_argument("--gui", action="store_true", help="open pybullet's window (needs a display)")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="folder for the log, written as FOLDER/<scene>/seed<N>-<stack>-<UTC time>.mcap (default: logs/ in "
        "the current folder), or a .mcap file path",
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing log file given with --out")
    p.add_argument("--no-log", action="store_true", help="do not write a log")
    add_overrides(
        p,
        "override a scene entry by its dotted path, value parsed as YAML (repeatable), "
        "e.g. --set planner.type=lattice --set localizer.noise.bias=0.1",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON instead of one line")
    live.add_arguments(p, "send the run's messages to Foxglove as they are produced", rate_without_live=True)
    p.set_defaults(func=run_live)


def run_live(args: argparse.Namespace) -> int:
    """:func:`run` with the sink --live/--rate/--wait-client ask for, stopped when the run ends."""
    with live.sink_from_args(args) as sink:
        args.sink = sink
        return run(args)


def _output(args: argparse.Namespace) -> tuple[Path | None, Path | None]:
    """(log file, log folder) from --out, checked and its folders created before the run starts."""
    from ._output import make_folder, prepare_file

    if args.no_log:
        return None, None
    if args.out is None:
        make_folder(Path.cwd() / "logs", "--out")
        return None, None
    if args.out.suffix == ".mcap":
        return prepare_file(args.out, "--out", overwrite=args.overwrite), None
    return None, make_folder(args.out, "--out")


def run(args: argparse.Namespace) -> int:
    from ..errors import BadInput
    from ..run.results import default_log_path
    from ..run.runner import run as run_scene
    from ..scene.refs import load_scene_ref

    if args.seed is not None and args.seed < 0:
        raise BadInput("--seed", None, "must be >= 0")
    if args.gui and not (os.environ.get("DISPLAY") or sys.platform in ("darwin", "win32")):
        raise BadInput(
            "--gui", None, "no display found (DISPLAY is unset); run without --gui, or under xvfb-run"
        )
    scene = load_scene_ref(args.scene, args.overrides)
    log_path, out_dir = _output(args)
    seed = scene.seed if args.seed is None else args.seed
    if log_path is None and not args.no_log:  # named here, so that an interrupted run can say where it is
        log_path = default_log_path(scene, seed, out_dir)
    try:
        result = run_scene(
            scene,
            seed=seed,
            log_path=log_path,
            record=not args.no_log,
            gui=args.gui,
            overwrite=args.overwrite,
            sink=getattr(args, "sink", None),
        )
    except KeyboardInterrupt:
        if log_path is not None and log_path.is_file():
            sys.stderr.write(f"gridnav: the log of the interrupted run: {log_path}\n")
        raise
    if args.json:
        import json

        from ..analysis.report import report_dict, report_from_result

        print(json.dumps(report_dict(report_from_result(result)), indent=2, allow_nan=False))
    else:
        print(result.line())
    return 0 if result.reached else 1
