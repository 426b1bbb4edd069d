"""tools/paste_tables.py on a synthetic sweep: a results.md written by the sweep's own markdown() is pasted
between a doc's markers (whole or a column subset), --check passes on the pasted doc and fails on a stale
block, and bad input (a column the summary lacks, a marker without its end, a results.md no block takes)
is one error line with exit 2. The repository's own markers name existing specs and parse."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from gridnav_bullet.analysis.sweep_stats import markdown
from gridnav_bullet.experiments.spec import spec_from_dict

REPO = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("paste_tables", REPO / "tools" / "paste_tables.py")
paste_tables = importlib.util.module_from_spec(_spec)
sys.modules["paste_tables"] = paste_tables  # dataclasses look their module up there
_spec.loader.exec_module(paste_tables)

SPEC = {
    "name": "demo",
    "scenes": ["scene1", "scene2"],
    "grid": {"stack": ["paper", "baseline"]},
    "group_by": ["stack"],
}


def _row(scene: str, stack: str, outcome: str, sim_time: float, contacts: int = 0) -> dict:
    return {
        "run_id": f"{scene}-stack={stack}-seed0",
        "scene": scene,
        "stack": stack,
        "seed": 0,
        "outcome": outcome,
        "reason": "" if outcome == "reached" else "StartBlocked: start | blocked",
        "arrived": outcome in ("reached", "missed"),
        "goal_tolerance": 0.3,
        "sim_time": sim_time,
        "path_length": 10.0,
        "contacts": contacts,
        "min_clearance": 0.05 + sim_time / 1000,
        "loc_error_mean": 0.03,
        "loc_error_max": 0.08,
        "replans": 1,
        "commands_issued": 20,
        "goal_distance": 0.1,
        "wall_time": 1.0,
    }


ROWS = [
    _row("scene1", "paper", "reached", 31.0),
    _row("scene1", "baseline", "reached", 19.4),
    _row("scene2", "paper", "reached", 56.9),
    _row("scene2", "baseline", "no_path", 12.0, contacts=2),
]


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    """A repository-like folder: sweeps/demo.yaml, out/results.md (from markdown()), docs/page.md."""
    (tmp_path / "sweeps").mkdir()
    (tmp_path / "sweeps" / "demo.yaml").write_text("name: demo\nscenes: [scene1, scene2]\n", encoding="utf-8")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "results.md").write_text(markdown(spec_from_dict(SPEC), ROWS), encoding="utf-8")
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "page.md").write_text(
        "# Page\n\nText before.\n\n<!-- table: sweeps/demo.yaml -->\n| typed | by hand |\n|---|---|\n"
        "| paper | 45/50 |\n<!-- end table -->\n\nBetween.\n\n"
        "<!-- table: sweeps/demo.yaml columns: stack, success, runs with contact -->\n<!-- end table -->\n\n"
        "<!-- table: sweeps/other.yaml -->\n| left | alone |\n<!-- end table -->\nText after.\n",
        encoding="utf-8",
    )
    (tmp_path / "sweeps" / "other.yaml").write_text("name: other\nscenes: [scene3]\n", encoding="utf-8")
    return tmp_path


def _main(tree: Path, *args: str) -> int:
    return paste_tables.main(
        [
            str(tree / "out" / "results.md"),
            "--docs",
            str(tree / "docs" / "page.md"),
            "--root",
            str(tree),
            *args,
        ]
    )


def test_pastes_the_summary_between_the_markers_and_leaves_the_rest(tree: Path, capsys) -> None:
    assert _main(tree, "--check") == 1  # the typed table is stale
    assert "differs from its results.md" in capsys.readouterr().out
    assert _main(tree) == 0
    text = (tree / "docs" / "page.md").read_text(encoding="utf-8")
    lines = text.splitlines()
    summary = (tree / "out" / "results.md").read_text(encoding="utf-8").split("## Summary\n\n")[1]
    full = summary.split("\n\n")[0].splitlines()
    at = lines.index("<!-- table: sweeps/demo.yaml -->")
    assert lines[at + 1 : at + 1 + len(full)] == full
    assert lines[at + 1 + len(full)] == "<!-- end table -->"
    assert "| baseline | 2 | 50% (1/2) |" in full[3]  # the synthetic figures, not the typed 45/50
    assert "45/50" not in text
    sub = lines.index("<!-- table: sweeps/demo.yaml columns: stack, success, runs with contact -->")
    assert lines[sub + 1 : sub + 6] == [
        "| stack | success | runs with contact |",
        "|---|---|---|",
        "| paper | 100% (2/2) | 0 |",
        "| baseline | 50% (1/2) | 1 |",
        "<!-- end table -->",
    ]
    assert (
        "| left | alone |" in text
        and text.startswith("# Page\n\nText before.")
        and text.endswith("Text after.\n")
    )
    assert _main(tree, "--check") == 0  # pasted: current
    assert "every table block is current" in capsys.readouterr().out


def test_check_fails_on_a_block_edited_after_pasting(tree: Path, capsys) -> None:
    assert _main(tree) == 0
    page = tree / "docs" / "page.md"
    page.write_text(page.read_text(encoding="utf-8").replace("50% (1/2)", "100% (2/2)", 1), encoding="utf-8")
    before = page.read_text(encoding="utf-8")
    capsys.readouterr()
    assert _main(tree, "--check") == 1
    out = capsys.readouterr().out
    assert "page.md:5: the table of sweeps/demo.yaml differs" in out
    assert "-| baseline | 2 | 100% (2/2)" in out and "+| baseline | 2 | 50% (1/2)" in out
    assert page.read_text(encoding="utf-8") == before  # --check writes nothing


def test_check_fails_on_a_results_md_of_a_newer_run(tree: Path, capsys) -> None:
    assert _main(tree) == 0
    rows = [*ROWS[:3], _row("scene2", "baseline", "reached", 33.0)]
    (tree / "out" / "results.md").write_text(markdown(spec_from_dict(SPEC), rows), encoding="utf-8")
    assert _main(tree, "--check") == 1
    assert "+| baseline | 100% (2/2) | 0 |" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda t: t.replace("runs with contact -->", "runs with a contact -->"),
            "no column 'runs with a contact'",
        ),
        (
            lambda t: t.replace("<!-- end table -->\n\nBetween", "\n\nBetween", 1),
            "has no '<!-- end table -->'",
        ),
        (lambda t: t.replace("sweeps/demo.yaml", "sweeps/other.yaml"), "no table block in the docs names"),
        (
            lambda t: t.replace("<!-- table: sweeps/other.yaml -->", "<!-- table:sweeps/other.yaml -->"),
            "must read",
        ),
    ],
    ids=["unknown-column", "unterminated", "no-block", "bad-marker"],
)
def test_bad_input_is_one_line_and_exit_2(tree: Path, capsys, edit, message: str) -> None:
    page = tree / "docs" / "page.md"
    before = edit(page.read_text(encoding="utf-8"))
    page.write_text(before, encoding="utf-8")
    assert _main(tree) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("paste_tables: error: ") and message in err and "\n" not in err
    assert page.read_text(encoding="utf-8") == before


def test_a_file_that_is_not_a_results_md_is_refused(tree: Path, capsys) -> None:
    (tree / "out" / "results.md").write_text("# Notes\n\nnothing\n", encoding="utf-8")
    assert _main(tree) == 2
    assert "not a sweep's results.md" in capsys.readouterr().err


def test_the_repository_blocks_name_sweep_specs_and_have_the_summary_heading() -> None:
    """Every marked table of README.md and docs/*.md names an existing spec and holds a table under the
    heading a paste of that sweep's results.md would write (the spec's grouping columns, then the summary's,
    or the marker's columns, each one the summary has)."""
    from gridnav_bullet.analysis.sweep_stats import _SCORE_HEADS
    from gridnav_bullet.experiments.spec import load_spec

    fixed = paste_tables.read_results_text(markdown(spec_from_dict(SPEC), ROWS)).head[1:]  # minus "stack"
    blocks = [b for d in paste_tables.default_docs() for b in paste_tables.find_blocks(d)]
    assert "sweeps/fields.yaml" in {b.spec for b in blocks}
    for b in blocks:
        where = f"{b.doc.name}:{b.start + 1}"
        spec = load_spec(REPO / b.spec)
        assert paste_tables.spec_name(b.spec) == spec.name, where
        # the score columns a summary has when its runs carry scores (BARN worlds: analysis/sweep_stats.py)
        scores = tuple(_SCORE_HEADS.values()) if any(s.startswith("barn:") for s in spec.scenes) else ()
        head = (*(spec.grouping() or ("scene",)), *fixed, *scores)
        want = list(b.columns) if b.columns else list(head)
        assert set(want) <= set(head), f"{where}: {sorted(set(want) - set(head))} not in the summary"
        table = b.doc.read_text(encoding="utf-8").splitlines()[b.start + 1 : b.end]
        assert table and paste_tables._cells(table[0]) == want, where
