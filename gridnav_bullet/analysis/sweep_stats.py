"""A sweep's summary: Wilson intervals, the grouped summary of its runs (reached, arrived, contacts, goal
distance, time to goal, commands) and its CSV and markdown tables (docs/sweeps.md shows them).

Result files of sweeps made before the ``goal_distance`` metric existed stay readable (their ``arrived``
follows from the outcome; the distance columns read n/a).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..experiments.spec import SweepSpec

#: z for a two-sided 95 % interval
Z95 = 1.959963984540054
#: the result columns, in table order (metrics are RunMetrics fields)
METRIC_COLUMNS = (
    "sim_time",
    "path_length",
    "contacts",
    "min_clearance",
    "loc_error_mean",
    "loc_error_max",
    "replans",
    "commands_issued",
    "goal_distance",
    "wall_time",
)
#: outcomes in which the stack stopped because it believed it was at the goal
ARRIVED_OUTCOMES = ("reached", "missed")
#: the benchmark scores a run of a scene with a ``scoring`` section carries (scoring.py), as result
#: columns; the tables show them only when some run has them
SCORE_COLUMNS = ("barn_score", "spl")

# ----------------------------------------------------------------------------------------------------------
# Summary statistics and tables
# ----------------------------------------------------------------------------------------------------------


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (default 95 %); (0, 1) when n = 0."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def arrived(row: Mapping[str, Any]) -> bool:
    """The stack stopped believing it was at the goal (outcome reached or missed), whatever the truth."""
    return row.get("outcome") in ARRIVED_OUTCOMES


@dataclass(frozen=True)
class GroupSummary:
    """One group of runs: key (the grouping values), n, successes (outcome reached), the Wilson 95 %
    interval of the success rate, mean contacts, mean and worst min clearance (m, over runs that moved),
    mean localization error (m), mean time to goal of the runs that reached it (s), mean commands issued;
    arrivals (outcome reached or missed) with their Wilson 95 % interval, the mean true final distance to
    the goal over the arrivals (m), and the 95th percentile over the arrivals of how far that distance
    exceeds the scene's goal tolerance (m; 0 when the truth was within it), and the runs with a contact;
    the mean BARN score and SPL over the runs that have one (a failed run scores 0; NaN when no run of the
    group has a score). Distances are NaN for result files written before the goal_distance metric
    existed."""

    key: tuple[Any, ...]
    n: int
    successes: int
    ci_low: float
    ci_high: float
    mean_contacts: float
    mean_clearance: float
    mean_loc_error: float
    worst_clearance: float = math.nan
    mean_time_reached: float = math.nan
    mean_commands: float = math.nan
    arrivals: int = 0
    arrived_ci_low: float = 0.0
    arrived_ci_high: float = 1.0
    mean_goal_distance: float = math.nan
    p95_goal_excess: float = math.nan
    runs_with_contact: int = 0
    mean_barn_score: float = math.nan
    mean_spl: float = math.nan

    @property
    def rate(self) -> float:
        return self.successes / self.n if self.n else math.nan

    @property
    def arrived_rate(self) -> float:
        return self.arrivals / self.n if self.n else math.nan


def summarize(rows: Iterable[Mapping[str, Any]], group_by: Sequence[str]) -> list[GroupSummary]:
    """Group rows by the ``group_by`` columns (in first-seen order of the sorted rows)."""
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple(row.get(g) for g in group_by), []).append(row)
    out = []
    for key, members in groups.items():
        n = len(members)
        k = sum(1 for r in members if r["outcome"] == "reached")
        lo, hi = wilson_interval(k, n)
        came = [r for r in members if arrived(r)]
        a_lo, a_hi = wilson_interval(len(came), n)
        touched = [v for v in _numbers(members, "contacts") if v > 0]
        out.append(
            GroupSummary(
                key,
                n,
                k,
                lo,
                hi,
                _mean(members, "contacts"),
                _mean(members, "min_clearance"),
                _mean(members, "loc_error_mean"),
                _min(members, "min_clearance"),
                _mean([r for r in members if r["outcome"] == "reached"], "sim_time"),
                _mean(members, "commands_issued"),
                len(came),
                a_lo,
                a_hi,
                _mean(came, "goal_distance"),
                _percentile(_goal_excess(came), 95.0),
                len(touched),
                _mean(members, "barn_score"),
                _mean(members, "spl"),
            )
        )
    return out


def _goal_excess(rows: Sequence[Mapping[str, Any]]) -> list[float]:
    """Per row with both numbers: max(0, true final distance to the goal - goal tolerance), m."""
    out = []
    for r in rows:
        d, tol = _numbers([r], "goal_distance"), _numbers([r], "goal_tolerance")
        if d and tol:
            out.append(max(0.0, d[0] - tol[0]))
    return out


def _percentile(vals: Sequence[float], q: float) -> float:
    """The q-th percentile (linear interpolation, numpy's default); NaN without values."""
    if not vals:
        return math.nan
    xs = sorted(vals)
    pos = (len(xs) - 1) * q / 100.0
    lo = int(math.floor(pos))
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (pos - lo)


def _numbers(rows: Sequence[Mapping[str, Any]], col: str) -> list[float]:
    """The column's numbers over the rows that have one (CSV cells are strings, "" = none)."""
    return [float(v) for r in rows if (v := r.get(col)) is not None and v != ""]


def _mean(rows: Sequence[Mapping[str, Any]], col: str) -> float:
    """Mean of a column over the rows that have a number in it; NaN when none has."""
    vals = _numbers(rows, col)
    return sum(vals) / len(vals) if vals else math.nan


def _min(rows: Sequence[Mapping[str, Any]], col: str) -> float:
    """Smallest number of a column; NaN when none has one."""
    vals = _numbers(rows, col)
    return min(vals) if vals else math.nan


def score_columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """The score columns (SCORE_COLUMNS) some row has a value in, in that order."""
    rows = list(rows)
    return [c for c in SCORE_COLUMNS if any(r.get(c) not in (None, "") for r in rows)]


def columns(spec: SweepSpec, rows: Iterable[Mapping[str, Any]] = ()) -> list[str]:
    """The result table's columns; the score columns some of ``rows`` have come before the log's."""
    return [
        "run_id",
        "scene",
        *spec.grid,
        *(("regime",) if spec.regimes else ()),
        *(("variant",) if spec.variants else ()),
        "seed",
        "outcome",
        "reason",
        "arrived",
        "goal_tolerance",
        *METRIC_COLUMNS,
        *score_columns(rows),
        "log",
    ]


def write_csv(rows: Sequence[Mapping[str, Any]], cols: Sequence[str], path: Path) -> None:
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(cols), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({c: ("" if r.get(c) is None else _cell(r.get(c))) for c in cols})


def _cell(v: Any) -> Any:
    return json.dumps(v) if isinstance(v, list | dict | bool) else v


def _fmt(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return "n/a" if not math.isfinite(v) else f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return str(v).replace("|", "\\|")


#: the summary's heading of each score column
_SCORE_HEADS = {"barn_score": "BARN score (mean)", "spl": "SPL (mean)"}


def markdown(spec: SweepSpec, rows: Sequence[Mapping[str, Any]]) -> str:
    """results.md: the summary by group, then every run."""
    group_by = spec.grouping() or ("scene",)
    scored = score_columns(rows)
    lines = [f"# Sweep {spec.name}", "", f"{len(rows)} runs; scenes: {', '.join(spec.scenes)}.", ""]
    lines += ["## Summary", ""]
    head = [
        *group_by,
        "n",
        "success",
        "95% CI (Wilson)",
        "arrived",
        "arrived 95% CI",
        "runs with contact",
        "mean contacts",
        "mean clearance (m)",
        "worst clearance (m)",
        "mean loc err (m)",
        "time to goal (s)",
        "commands",
        "final dist. of arrivals (m)",
        "p95 beyond tolerance (m)",
        *(_SCORE_HEADS[c] for c in scored),
    ]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in summarize(rows, group_by):
        cells = [
            *(_fmt(v) for v in g.key),
            str(g.n),
            f"{100 * g.rate:.0f}% ({g.successes}/{g.n})",
            f"{100 * g.ci_low:.0f}-{100 * g.ci_high:.0f}%",
            f"{100 * g.arrived_rate:.0f}% ({g.arrivals}/{g.n})",
            f"{100 * g.arrived_ci_low:.0f}-{100 * g.arrived_ci_high:.0f}%",
            str(g.runs_with_contact),
            _fmt(g.mean_contacts),
            _fmt(g.mean_clearance),
            _fmt(g.worst_clearance),
            _fmt(g.mean_loc_error),
            _fmt(g.mean_time_reached),
            _fmt(g.mean_commands),
            _fmt(g.mean_goal_distance),
            _fmt(g.p95_goal_excess),
            *(_fmt(getattr(g, f"mean_{c}")) for c in scored),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Runs", ""]
    cols = [c for c in columns(spec, rows) if c not in ("run_id", "log", "wall_time")]
    lines += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c)) for c in cols) + " |")
    return "\n".join(lines) + "\n"
