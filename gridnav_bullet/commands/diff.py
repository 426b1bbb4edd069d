"""``gridnav diff A B``: are two run logs (or two folders of them) the same run, message by message?"""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "diff",
        help="compare two run logs (or two folders of logs) message by message",
        description=(
            "Compare two MCAP run logs, or two folders of them (subfolders too, such as two gridnav run "
            "--out folders) matched by path and file name, the run time of a default log name left out: "
            "per topic the "
            "sequence of (log time, message bytes), the metadata (except the start time), the scene "
            "attachment and the outcome record (except wall time, real-time factor and planning time). "
            "Prints the first difference per topic. Exit 0 when identical, 1 on a difference, 2 when a "
            "file is missing or not a gridnav log."
        ),
        epilog=(
            "examples:\n  gridnav run scene1 --out before/scene1.mcap\n"
            "  gridnav run scene1 --out after/scene1.mcap\n"
            "  gridnav diff before/scene1.mcap after/scene1.mcap\n"
            "  gridnav run scene2 --out runs-a\n  gridnav run scene2 --out runs-b\n"
            "  gridnav diff runs-a runs-b    # runs-a/scene2/seed0-paper-<time>.mcap against runs-b's\n"
            "  gridnav diff out/behaviour-before/logs out/behaviour-after/logs"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("a", type=Path, metavar="A", help="a log file or a folder of logs")
    p.add_argument("b", type=Path, metavar="B", help="a log file or a folder of logs")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..recording.compare import compare_paths

    results = compare_paths(args.a, args.b)
    different = [r for r in results if not r.identical]
    for r in different:
        print(f"{_shown(r.a, args.a)}: differs")
        for d in r.differences:
            print(f"  {d.line()}")
    topics = max((r.topics for r in results), default=0)
    messages = sum(r.messages for r in results)
    verdict = "identical" if not different else f"{len(different)} of {len(results)} differ"
    print(f"{len(results)} log(s), up to {topics} topics, {messages} messages compared: {verdict}")
    return 1 if different else 0


def _shown(path: Path, root: Path) -> str:
    """A compared log's name: its path inside the folder compared, or its file name."""
    return path.relative_to(root).as_posix() if root.is_dir() and path.is_relative_to(root) else path.name
