"""``gridnav play LOG [LOG ...] [--json]``: the figures of one or more run logs, with how many times each
recovery of the run's list ran (by the events that mark its runs, gridnav_bullet/stack/recovery.py); ``gridnav
play LOG --live [HOST:]PORT [--rate R]``: also stream the log to Foxglove."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import yaml

from ..recording import live

#: (field, heading, format) of the one-row-per-run table
_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("scene", "scene", "{}"),
    ("seed", "seed", "{}"),
    ("stack", "stack", "{}"),
    ("outcome", "outcome", "{}"),
    ("duration", "time s", "{:.1f}"),
    ("path_length", "driven m", "{:.2f}"),
    ("replans", "replans", "{}"),
    ("stops", "stops", "{}"),
    ("contacts", "contacts", "{}"),
    ("min_clearance", "min clr m", "{:.3f}"),
    ("position_error_rms", "err rms m", "{:.3f}"),
    ("position_error_max", "err max m", "{:.3f}"),
    ("commands_issued", "cmds", "{}"),
    ("recoveries", "recoveries", "{}"),
)

#: (field, label, format, unit) of the one-run table
_ROWS: tuple[tuple[str, str, str, str], ...] = (
    ("file", "log", "{}", ""),
    ("scene", "scene", "{}", ""),
    ("seed", "seed", "{}", ""),
    ("stack", "stack", "{}", ""),
    ("outcome", "outcome", "{}", ""),
    ("reason", "reason", "{}", ""),
    ("truncated", "truncated", "{}", ""),
    ("duration", "duration", "{:.2f}", "s"),
    ("path_length", "path length driven (true)", "{:.3f}", "m"),
    ("planned_length", "first plan length", "{:.3f}", "m"),
    ("replans", "replans", "{}", ""),
    ("stops", "obstacle stops", "{}", ""),
    ("contacts", "contact episodes", "{}", ""),
    ("contact_steps", "control steps in contact", "{}", ""),
    ("min_clearance", "min true clearance", "{:.3f}", "m"),
    ("position_error_rms", "position error RMS", "{:.3f}", "m"),
    ("position_error_p95", "position error 95th pct", "{:.3f}", "m"),
    ("position_error_max", "position error max", "{:.3f}", "m"),
    ("heading_error_rms", "heading error RMS", "{:.4f}", "rad"),
    ("heading_error_p95", "heading error 95th pct", "{:.4f}", "rad"),
    ("heading_error_max", "heading error max", "{:.4f}", "rad"),
    ("commands_issued", "commands issued", "{}", ""),
    ("control_steps", "control steps", "{}", ""),
    ("recoveries", "recovery runs", "{}", ""),
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "play",
        help="summarize run logs: outcome, path length, replans, clearance, localization error",
        description=(
            "Read one or more MCAP run logs and print their figures, computed from the logged topics: one "
            "log gives a table of every figure, several give one row per run. 'recovery runs' counts the "
            "runs of each recovery of the run's list by the events that mark them (a row of the table "
            "names only those that ran). A truncated log (the run was "
            "killed) is read up to its last complete chunk, with a warning on stderr. Exit 2 when a file is "
            "not a gridnav log."
        ),
        epilog="examples:\n  gridnav play logs/scene1/seed0-paper-*.mcap\n  gridnav play logs/*/*.mcap --json\n"
        "(gridnav run writes logs/<scene>/seed<N>-<stack>-<UTC time>.mcap unless --out names the file)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "logs", nargs="+", type=Path, metavar="LOG", help="MCAP log file(s) written by gridnav run"
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print JSON instead: for one log its record (an object, the record of gridnav run --json, and "
        "'recoveries': {name: runs}), for several logs a list of them",
    )
    live.add_arguments(p, "stream the log to Foxglove, paced by its log times,", rate_without_live=False)
    p.set_defaults(func=run_live)


def run_live(args: argparse.Namespace) -> int:
    """:func:`run`, then with --live: stream the one log to Foxglove, paced by its log times."""
    from ..errors import BadInput

    if args.live is None:
        for flag, given in (("--rate", args.rate is not None), ("--wait-client", args.wait_client)):
            if given:
                raise BadInput(flag, None, "needs --live")
        return run(args)
    if len(args.logs) != 1:
        raise BadInput("--live", None, f"streams one log at a time; got {len(args.logs)}")
    with live.sink_from_args(args) as sink:
        code = run(args)  # the figures first: they also check that the file is a gridnav log
        sys.stdout.flush()
        live.stream_log(args.logs[0], sink)
    return code


def _cell(fmt: str, value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return fmt.format(value)


def recovery_runs(log: Any) -> dict[str, int | None]:
    """How many times each recovery of the run's list ran (every known one for a log without a list)."""
    from ..stack.recovery_list import count_runs, listed

    try:
        scene = yaml.safe_load(log.scene_text) if log.scene_text.strip() else None
    except yaml.YAMLError:
        scene = None
    return count_runs(log.events, listed(scene))


def _runs_text(runs: dict[str, int | None], every: bool) -> str:
    """ "replan 2, backup 0, start_snap -": each recovery's runs (every: also those that did not run)."""
    shown = [(n, c) for n, c in runs.items() if every or c]
    return ", ".join(f"{n} {'-' if c is None else c}" for n, c in shown) or "-"


def single_table(summary: dict[str, Any]) -> str:
    """Every figure of one run, one per line."""
    width = max(len(label) for _, label, _, _ in _ROWS)
    lines = []
    for key, label, fmt, unit in _ROWS:
        value = summary[key]
        text = _runs_text(value, True) if key == "recoveries" else _cell(fmt, value)
        lines.append(f"{label:<{width}}  {text}{' ' + unit if unit and text != '-' else ''}")
    return "\n".join(lines)


def runs_table(summaries: list[dict[str, Any]]) -> str:
    """One row per run, columns aligned."""
    header = ["log", *(h for _, h, _ in _COLUMNS)]
    rows = [
        [
            Path(s["file"]).name,
            *(_runs_text(s[k], False) if k == "recoveries" else _cell(fmt, s[k]) for k, _, fmt in _COLUMNS),
        ]
        for s in summaries
    ]
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    return "\n".join(
        "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in [header, *rows]
    )


def run(args: argparse.Namespace) -> int:
    from ..analysis.report import report_dict, report_from_log
    from ..analysis.summary import summarize
    from ..recording import read

    summaries, records = [], []
    for path in args.logs:
        log = read(path)
        for warning in log.warnings:
            sys.stderr.write(f"gridnav: warning: {warning}\n")
        runs = recovery_runs(log)
        summaries.append({**summarize(log).as_dict(), "recoveries": runs})
        records.append({**report_dict(report_from_log(log)), "recoveries": runs})
    if args.json:
        print(json.dumps(records[0] if len(records) == 1 else records, indent=2, allow_nan=False))
    elif len(summaries) == 1:
        print(single_table(summaries[0]))
    else:
        print(runs_table(summaries))
    return 0
