"""``gridnav sweep SPEC.yaml -o DIR [--workers N] [--executor process|ray] [--resume] [--plot FILE.png]``."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a grid of scenes x overrides x seeds in parallel and tabulate the results",
        description=(
            "Run every combination of a sweep spec (scenes x grid values x regimes x variants x seeds; "
            "format in docs/sweeps.md) in parallel processes, one MCAP log per run in DIR/logs. Writes "
            "DIR/results.csv and DIR/results.md (every run and a grouped summary: reached and arrived "
            "rates with Wilson 95 % intervals, contacts, true final distance to the goal). A run whose DIR/runs/<id>.json exists is finished: --resume skips it."
        ),
        epilog="examples:\n  gridnav sweep sweeps/headline.yaml -o out/headline --workers 2 --plot out/headline.png\n"
        "  gridnav sweep sweeps/headline.yaml -o out/headline --resume",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("spec", type=Path, help="sweep spec (YAML)")
    p.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    p.add_argument(
        "--workers",
        type=int,
        default=max(1, os.cpu_count() or 1),
        help="parallel runs (default: the number of CPUs)",
    )
    p.add_argument("--executor", choices=("process", "ray"), default="process", help="default: process")
    p.add_argument("--resume", action="store_true", help="skip finished runs of an earlier invocation")
    p.add_argument("--plot", type=Path, default=None, help="also draw the headline plot to this PNG")
    p.add_argument(
        "--plot-x",
        default=None,
        help="x column of the plot (default: regime when the spec has regimes, else localizer.level)",
    )
    p.add_argument("--plot-line", default="stack", help="one line per value of (default: %(default)s)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..analysis.headline_plot import plot_headline
    from ..analysis.sweep_stats import arrived
    from ..experiments.spec import expand, load_spec
    from ..experiments.sweep import result_path, run_sweep
    from ._output import check_folder, prepare_file

    spec = load_spec(args.spec)
    check_folder(args.out, "-o")  # created once the spec's runs are valid: a bad spec leaves no folder
    if args.plot is not None:  # checked before hours of runs, not after them
        prepare_file(args.plot, "--plot", overwrite=True)
    try:
        report = run_sweep(
            spec,
            args.out,
            workers=args.workers,
            executor=args.executor,
            resume=args.resume,
            source=str(args.spec),
        )
    except KeyboardInterrupt:
        tasks = expand(spec, args.out)
        done = sum(1 for t in tasks if result_path(args.out, t.run_id).is_file())
        again = shlex.join(["gridnav", "sweep", str(args.spec), "-o", str(args.out), "--resume"])
        sys.stderr.write(
            f"gridnav: sweep {spec.name} stopped with {done} of {len(tasks)} runs finished (a run cut short "
            f"has its log marked aborted and runs again); resume with: {again}\n"
        )
        raise
    reached = sum(1 for r in report.rows if r["outcome"] == "reached")
    came = sum(1 for r in report.rows if arrived(r))
    print(
        f"sweep {spec.name}: {report.total} runs ({report.executed} run now, {report.skipped} finished "
        f"before) in {report.wall_time:.1f} s; reached {reached}/{len(report.rows)}, arrived "
        f"{came}/{len(report.rows)}; "
        f"tables {report.results_csv} {report.results_md}"
    )
    if args.plot is not None:
        print(f"plot {plot_headline(report.results_csv, args.plot, x=args.plot_x, line=args.plot_line)}")
    return 0
