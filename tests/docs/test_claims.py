"""docs/claims.yaml: every single-run outcome and figure that README.md and docs/*.md quote, run and compared.

Each claim is one run (a scene as ``gridnav run`` takes it, its ``--set`` items, its seed; run here through
``gridnav_bullet.run.runner.run`` without a log), with the outcome and figures the docs give and where they
give them, or the output of a doc's Python example that another test already runs and compares (``tested_by``:
that test must exist and hold the quoted output). A claim fails naming itself, the doc and anchor that quote
it, the command, what the claim says and what the run gave. The index tests check the file itself: every
anchor occurs in its doc, every figure is a metric a run has, and every row of docs/faults.md's fault scene
table has a claim per stack whose outcome and time are the row's (a new row without its claims fails).
"""

from __future__ import annotations

import ast
import importlib.util
import math
import os
import re
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import pytest
import yaml

from gridnav_bullet.run.results import OUTCOMES, RunMetrics

REPO = Path(__file__).resolve().parents[2]
CLAIMS_FILE = REPO / "docs" / "claims.yaml"
#: what a figure may name: a RunMetrics field or a score of the run
METRICS = {f.name for f in fields(RunMetrics)} - {"wall_time", "real_time_factor", "plan_time"}
SCORES = {"barn_score", "spl"}
FIGURE = re.compile(r"^\s*(-?\d+(?:\.\d+)?)\s*(?:\+-\s*(\d+(?:\.\d+)?))?\s*$")


@dataclass(frozen=True)
class Figure:
    """A quoted number and how far the run may be from it (0: exactly)."""

    value: float
    tolerance: float

    def holds(self, got: float) -> bool:
        return math.isfinite(got) and abs(got - self.value) <= self.tolerance + 1e-9

    def text(self) -> str:
        return f"{self.value:g}" + (f" +- {self.tolerance:g}" if self.tolerance else "")


@dataclass(frozen=True)
class Claim:
    """One entry of docs/claims.yaml (the file's header says what each key means)."""

    id: str
    quoted: tuple[tuple[str, str], ...]
    run: str | None = None
    set: tuple[str, ...] = ()
    seed: int = 0
    outcome: str | None = None
    reason: str | None = None
    figures: tuple[tuple[str, Figure], ...] = ()
    tested_by: tuple[str, str] | None = None
    needs: str | None = None

    def command(self) -> str:
        sets = "".join(f" --set {s}" for s in self.set)
        return f"gridnav run {self.run}{sets} --seed {self.seed}"

    def where(self) -> str:
        return "; ".join(f"{doc}: {anchor!r}" for doc, anchor in self.quoted)

    def figure(self, name: str) -> Figure | None:
        return dict(self.figures).get(name)


def _figure(raw: Any, where: str) -> Figure:
    if isinstance(raw, bool):
        raise ValueError(f"{where}: a figure is a number or 'value +- tolerance'")
    if isinstance(raw, int | float):
        return Figure(float(raw), 0.0)
    m = FIGURE.match(str(raw))
    if m is None:
        raise ValueError(f"{where}: {raw!r} is not a number or 'value +- tolerance'")
    return Figure(float(m.group(1)), float(m.group(2) or 0.0))


def load_claims(path: Path = CLAIMS_FILE) -> list[Claim]:
    """The claims of the file, checked for form (not for truth: that is what the runs are for)."""
    raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    out = []
    for i, entry in enumerate(raw["claims"]):
        where = f"{path.name}: claims[{i}] ({entry.get('id', '?')})"
        known = {"id", "quoted", "run", "set", "seed", "outcome", "reason", "figures", "tested_by", "needs"}
        extra = set(entry) - known
        if extra:
            raise ValueError(f"{where}: unknown keys {sorted(extra)}")
        tested_by = entry.get("tested_by")
        if (entry.get("run") is None) == (tested_by is None):
            raise ValueError(f"{where}: give either run or tested_by")
        out.append(
            Claim(
                id=str(entry["id"]),
                quoted=tuple((q["doc"], q["anchor"]) for q in entry["quoted"]),
                run=entry.get("run"),
                set=tuple(entry.get("set", ())),
                seed=int(entry.get("seed", 0)),
                outcome=entry.get("outcome"),
                reason=entry.get("reason"),
                figures=tuple(
                    (k, _figure(v, f"{where}: {k}")) for k, v in (entry.get("figures") or {}).items()
                ),
                tested_by=(tested_by["test"], tested_by["expects"]) if tested_by is not None else None,
                needs=entry.get("needs"),
            )
        )
    return out


CLAIMS = load_claims()


def _skip_without(module: str | None) -> None:
    """A claim about an optional package (the examples) skips without it, and fails without it under CI."""
    if module is None or importlib.util.find_spec(module) is not None:
        return
    why = f"{module} is not installed"
    if os.environ.get("CI"):
        pytest.fail(f"{why}: under CI it must be", pytrace=False)
    pytest.skip(why)


def _test_source(test: str) -> str:
    """The source of a test function named as ``path::function`` (path from the repository root)."""
    path, _, name = test.partition("::")
    source = (REPO / path).read_text(encoding="utf-8")
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef) and node.name == name:
            return ast.get_source_segment(source, node) or ""
    raise AssertionError(f"{path} has no test {name}")


def _run_scene(claim: Claim) -> tuple[list[str], str]:
    """Run the claim's scene without a log; (the problems found, what the run gave in one line)."""
    from gridnav_bullet.run.runner import run
    from gridnav_bullet.scene.refs import load_scene_ref

    result = run(load_scene_ref(claim.run, list(claim.set)), seed=claim.seed, record=False)
    got = {**{f.name: float(getattr(result.metrics, f.name)) for f in fields(RunMetrics)}, **result.scores}
    problems = []
    if claim.outcome is not None and result.outcome != claim.outcome:
        problems.append(f"outcome {result.outcome} where the claim says {claim.outcome}")
    if claim.reason is not None and claim.reason not in result.reason:
        problems.append(f"reason {result.reason!r} without {claim.reason!r}")
    for name, fig in claim.figures:
        value = float(got.get(name, math.nan))
        if not fig.holds(value):
            problems.append(f"{name} {value:.4g} where the claim says {fig.text()}")
    gave = f"{result.outcome}" + (f" ({result.reason})" if result.reason else "")
    gave += "".join(f", {name} {float(got.get(name, math.nan)):.4g}" for name, _ in claim.figures)
    return problems, gave


RUNS = [c for c in CLAIMS if c.run is not None]


@pytest.mark.parametrize("claim", RUNS, ids=[c.id for c in RUNS])
def test_claim(claim: Claim) -> None:
    _skip_without(claim.needs)
    problems, gave = _run_scene(claim)
    if problems:
        pytest.fail(
            f"claim {claim.id} (quoted in {claim.where()}): `{claim.command()}`: "
            + "; ".join(problems)
            + f". The run gave: {gave}. Change the docs and docs/claims.yaml to what the code does.",
            pytrace=False,
        )


def test_the_claims_are_well_formed_and_quoted_where_they_say() -> None:
    ids = [c.id for c in CLAIMS]
    assert len(ids) == len(set(ids)), sorted(i for i in ids if ids.count(i) > 1)
    for c in CLAIMS:
        assert c.quoted, f"{c.id}: no doc quotes it"
        for doc, anchor in c.quoted:
            path = REPO / doc
            assert path.is_file(), f"{c.id}: no doc {doc}"
            assert anchor in path.read_text(encoding="utf-8"), f"{c.id}: {doc} has no {anchor!r}"
        if c.tested_by is not None:
            test, expects = c.tested_by
            assert expects in _test_source(test), f"{c.id}: {test} does not compare with {expects!r}"
            continue
        assert c.outcome in OUTCOMES, f"{c.id}: outcome {c.outcome!r}"
        for name, _ in c.figures:
            assert name in METRICS | SCORES, (
                f"{c.id}: {name} is not a run's figure ({sorted(METRICS | SCORES)})"
            )


def test_a_wrong_claim_fails_naming_the_claim_the_doc_and_the_run() -> None:
    """The comparison itself: a claim one control step off in time, or with another outcome, fails."""
    base = next(c for c in CLAIMS if c.id == "faults-blackout_long-paper")
    time = base.figure("sim_time")
    assert time is not None
    late = Figure(time.value + 0.1, 0.05)
    wrong = replace(base, figures=(("sim_time", late),), outcome="reached")
    problems, gave = _run_scene(wrong)
    assert problems == [
        f"outcome {base.outcome} where the claim says reached",
        f"sim_time {time.value:.4g} where the claim says {late.text()}",
    ]
    assert gave.startswith(f"{base.outcome} (")


def _fault_table() -> tuple[list[str], list[list[str]]]:
    """docs/faults.md's fault scene table: its heading cells and rows of cells."""
    text = (REPO / "docs" / "faults.md").read_text(encoding="utf-8")
    section = text.split("## Fault scenes (scenes/faults/)", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")]
    cells = [[c.strip() for c in r.strip().strip("|").split("|")] for r in rows]
    return cells[0], cells[2:]


def test_every_row_of_the_fault_scene_table_has_its_claims() -> None:
    """Each (scene, stack) cell of docs/faults.md's single-run table is a claim quoted by the row's first
    cell (the row's scene, seed 0, `--set stack=<column>`), and the cell says the claim's outcome and, when
    the claim has one, its simulated time (s, as the claim has it)."""
    head, rows = _fault_table()
    stacks = head[2:]
    assert head[:2] == ["scene", "expect"] and stacks == ["paper", "baseline"], head
    scenes = sorted(p.stem for p in (REPO / "scenes" / "faults").glob("*.yaml"))
    assert sorted(r[0].split()[0] for r in rows) == scenes, "one row per fault scene"
    for row in rows:
        scene = row[0].split()[0]
        expect = yaml.safe_load((REPO / "scenes" / "faults" / f"{scene}.yaml").read_text(encoding="utf-8"))[
            "expect"
        ]
        assert row[1] == expect, f"faults.md: {scene}: expect {row[1]!r}, the scene file says {expect!r}"
        for stack, cell in zip(stacks, row[2:], strict=True):
            row_anchor = ("docs/faults.md", f"| {row[0]} |")
            mine = [c for c in CLAIMS if row_anchor in c.quoted and f"stack={stack}" in c.set]
            assert len(mine) == 1, f"faults.md: {scene} / {stack}: {len(mine)} claims (want one)"
            claim = mine[0]
            assert claim.run in (scene, f"faults/{scene}") and claim.seed == 0, (
                f"{claim.id}: runs another scene"
            )
            assert cell.split(",")[0].split()[0] == claim.outcome, (
                f"{scene} / {stack}: {cell!r} vs {claim.id}"
            )
            time = claim.figure("sim_time")
            if time is not None:
                assert f"{time.value:g} s" in cell, f"{scene} / {stack}: {cell!r} vs {claim.id} {time.text()}"
            assert claim.figure("contacts") == Figure(0.0, 0.0), f"{claim.id}: the table says no contact"
