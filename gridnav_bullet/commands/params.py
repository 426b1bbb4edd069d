"""``gridnav params``: write the parameter reference (docs/parameters.md) from the parameter dataclasses, or
check that it is current."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    from ..paths import DATA_DIR, REPO_DIR

    # a checkout's docs/; installed from a wheel (no docs/ of its own), the current folder's
    default = REPO_DIR / "docs" / "parameters.md" if DATA_DIR == REPO_DIR else Path("docs", "parameters.md")
    p = sub.add_parser(
        "params",
        help="write the parameter reference (docs/parameters.md), or --check that it is current",
        description=(
            "Write the reference of every value a scene can set (name, type, default, bounds, doc), read "
            "from the parameter dataclasses of the scene sections and of every built-in component, with "
            "what each stack and localizer preset sets. --check writes nothing and exits 1 when the file "
            "differs from what would be written."
        ),
    )
    p.add_argument(
        "-o", "--output", type=Path, default=default, help=f"the page to write or check (default: {default})"
    )
    p.add_argument("--check", action="store_true", help="exit 1 (with one line) when the page is stale")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..scene.reference import count_params, render, stale

    if args.check:
        reason = stale(args.output)
        if reason is not None:
            sys.stderr.write(f"gridnav: {reason}\n")
            return 1
        print(f"{args.output} is current")
        return 0
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(render(), encoding="utf-8")
    print(f"wrote {args.output} ({count_params()} values)")
    return 0
