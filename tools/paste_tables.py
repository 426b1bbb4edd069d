"""Paste sweep tables into the docs from the sweeps' own results.md, so that no sweep table is typed by hand.

A doc marks a table that comes from a sweep with two HTML comments (invisible in rendered Markdown):

    <!-- table: sweeps/fields.yaml -->
    | stack | n | success | ... |
    ...
    <!-- end table -->

optionally naming the summary columns to keep, in results.md's heading words and in the order wanted:

    <!-- table: sweeps/fields.yaml columns: stack, success, 95% CI (Wilson), runs with contact -->

``python tools/paste_tables.py out/fields/results.md`` (a results.md as ``gridnav sweep`` writes it:
``# Sweep <name>``, then ``## Summary`` with the grouped table) replaces every block whose spec file's
``name:`` is that sweep's name, in README.md and docs/*.md (or the ``--docs`` given), with the summary table
(those columns of it). ``--check`` writes nothing and exits 1 when a block differs from what it would paste,
printing each stale block and the difference. Several results.md may be given at once. Exit 2 on bad input:
a results.md without a summary, a column it lacks, a marker without its end, a results.md that no block
takes.
"""

from __future__ import annotations

import argparse
import difflib
import re
import sys
from collections.abc import Sequence
from contextlib import suppress
from dataclasses import dataclass
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
#: the opening marker: the spec (a path from the repository root), then optionally the columns to keep
OPEN = re.compile(r"^<!-- table: (?P<spec>\S+?)(?: columns: (?P<columns>.*?))? -->\s*$")
CLOSE = "<!-- end table -->"


class PasteError(Exception):
    """Bad input: the message names the file (and line) at fault."""


@dataclass(frozen=True)
class Results:
    """A sweep's results.md: its sweep name and the summary table (heading cells, then rows of cells)."""

    path: Path
    sweep: str
    head: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]

    def table(self, columns: Sequence[str] | None = None) -> list[str]:
        """The summary as Markdown lines, with only ``columns`` (in that order) when given."""
        if columns:
            missing = [c for c in columns if c not in self.head]
            if missing:
                raise PasteError(
                    f"{self.path}: the summary has no column {missing[0]!r}; it has: {', '.join(self.head)}"
                )
            keep = [self.head.index(c) for c in columns]
        else:
            keep = list(range(len(self.head)))
        lines = [_row([self.head[i] for i in keep]), "|" + "---|" * len(keep)]
        lines += [_row([r[i] for i in keep]) for r in self.rows]
        return lines


@dataclass(frozen=True)
class Block:
    """A marked table in a doc: lines [start, end] are the markers (0-based), the table between them."""

    doc: Path
    start: int
    end: int
    spec: str
    columns: tuple[str, ...] | None


def _row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _cells(line: str) -> list[str]:
    """The cells of a Markdown table row; ``\\|`` inside a cell stays (results.md escapes | that way)."""
    inner = line.strip()
    if not (inner.startswith("|") and inner.endswith("|")):
        raise ValueError(line)
    return [c.strip() for c in re.split(r"(?<!\\)\|", inner[1:-1])]


def read_results(path: Path) -> Results:
    """Parse a results.md: the ``# Sweep <name>`` heading and the table under ``## Summary``."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PasteError(f"{path}: cannot read ({exc})") from None
    return read_results_text(text, path)


def read_results_text(text: str, path: Path = Path("results.md")) -> Results:
    """:func:`read_results` on the text of a results.md (``path`` names it in errors)."""
    lines = text.splitlines()
    m = re.fullmatch(r"# Sweep (\S+)", lines[0].strip()) if lines else None
    if m is None:
        raise PasteError(f"{path}: not a sweep's results.md (its first line is not '# Sweep <name>')")
    try:
        at = lines.index("## Summary")
    except ValueError:
        raise PasteError(f"{path}: no '## Summary' section") from None
    table = []
    for line in lines[at + 1 :]:
        if line.startswith("|"):
            table.append(line)
        elif table or line.startswith("#"):
            break
    if len(table) < 2:
        raise PasteError(f"{path}: the '## Summary' section has no table")
    head = tuple(_cells(table[0]))
    rows = tuple(tuple(_cells(r)) for r in table[2:])
    return Results(path, m.group(1), head, rows)


def find_blocks(doc: Path) -> list[Block]:
    """Every marked table of a doc, in order."""
    lines = doc.read_text(encoding="utf-8").splitlines()
    blocks, i = [], 0
    while i < len(lines):
        m = OPEN.match(lines[i])
        if m is None:
            if lines[i].startswith("<!-- table:"):
                raise PasteError(
                    f"{doc}:{i + 1}: a table marker must read '<!-- table: SPEC [columns: A, B] -->'"
                )
            i += 1
            continue
        end = next((j for j in range(i + 1, len(lines)) if lines[j].strip() == CLOSE), None)
        nested = next((j for j in range(i + 1, end or len(lines)) if OPEN.match(lines[j])), None)
        if end is None or nested is not None:
            raise PasteError(f"{doc}:{i + 1}: '{lines[i].strip()}' has no '{CLOSE}' before the next marker")
        cols = m.group("columns")
        columns = tuple(c.strip() for c in cols.split(",")) if cols else None
        blocks.append(Block(doc, i, end, m.group("spec"), columns))
        i = end + 1
    return blocks


def spec_name(spec: str, root: Path = REPO) -> str:
    """The ``name:`` of a sweep spec file (a path from the repository root)."""
    path = root / spec
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise PasteError(f"{spec}: cannot read the sweep spec ({exc})") from None
    if not isinstance(raw, dict) or not isinstance(raw.get("name"), str):
        raise PasteError(f"{spec}: the sweep spec has no name")
    return raw["name"]


@dataclass(frozen=True)
class Change:
    """One block whose table differs from the results' (old and new lines of the table)."""

    block: Block
    old: list[str]
    new: list[str]

    def where(self) -> str:
        doc = self.block.doc
        with suppress(ValueError):
            doc = doc.resolve().relative_to(Path.cwd())
        return f"{doc}:{self.block.start + 1}"


def paste(
    results: Sequence[Results], docs: Sequence[Path], *, write: bool, root: Path = REPO
) -> list[Change]:
    """Put each results' summary into the blocks of ``docs`` whose spec is that sweep; return the blocks
    that changed (written when ``write``). A results.md that no block takes is an error."""
    by_name = {}
    for r in results:
        if r.sweep in by_name:
            raise PasteError(f"{r.path}: sweep {r.sweep!r} given twice ({by_name[r.sweep].path})")
        by_name[r.sweep] = r
    taken: set[str] = set()
    changes: list[Change] = []
    for doc in docs:
        lines = doc.read_text(encoding="utf-8").splitlines()
        edits = []
        for block in find_blocks(doc):
            name = spec_name(block.spec, root)
            if name not in by_name:
                continue
            taken.add(name)
            new = by_name[name].table(block.columns)
            old = lines[block.start + 1 : block.end]
            if old != new:
                changes.append(Change(block, old, new))
                edits.append((block, new))
        if write and edits:
            for block, new in reversed(edits):
                lines[block.start + 1 : block.end] = new
            doc.write_text("\n".join(lines) + "\n", encoding="utf-8")
    unused = [r for r in results if r.sweep not in taken]
    if unused:
        raise PasteError(
            f"{unused[0].path}: no table block in the docs names a spec of sweep {unused[0].sweep!r}"
        )
    return changes


def default_docs(root: Path = REPO) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "results", nargs="+", type=Path, help="a sweep's results.md (gridnav sweep writes it)"
    )
    parser.add_argument(
        "--docs", nargs="+", type=Path, help="the docs to paste into (default README.md, docs/*.md)"
    )
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 when a block is stale")
    parser.add_argument(
        "--root",
        type=Path,
        default=REPO,
        help="the folder the markers' spec paths start from (default: the repository)",
    )
    args = parser.parse_args(argv)
    try:
        results = [read_results(p) for p in args.results]
        docs = args.docs or default_docs(args.root)
        for d in docs:
            if not d.is_file():
                raise PasteError(f"{d}: no such doc")
        changes = paste(results, docs, write=not args.check, root=args.root)
    except PasteError as exc:
        print(f"paste_tables: error: {exc}", file=sys.stderr)
        return 2
    for c in changes:
        if args.check:
            print(f"{c.where()}: the table of {c.block.spec} differs from its results.md:")
            sys.stdout.writelines(
                f"  {d}\n" for d in difflib.unified_diff(c.old, c.new, "doc", "results", lineterm="")
            )
        else:
            print(f"{c.where()}: pasted the table of {c.block.spec}")
    if args.check:
        if not changes:
            print("every table block is current")
        return 1 if changes else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
