"""Sweeps: a grid of scenes x component overrides x parameter values x seeds, run in parallel processes,
resumable, summarised in tables (format and examples in docs/sweeps.md).

Each run writes DIR/runs/<run id>.json (its result) and DIR/logs/<run id>.mcap (its log); a run whose JSON
exists is finished and is not run again with ``resume``. After the runs, DIR/results.csv holds one row per
run and DIR/results.md the same table plus a grouped summary: n; the rate of runs that ``reached`` the goal
(the truth within the scene's goal tolerance) and the rate of runs that ``arrived`` (the stack stopped,
believing it was at the goal: outcome reached or missed), each with a Wilson 95 % interval; contacts; the
true final distance to the goal; time to goal; commands issued.

Result files of sweeps made before the ``goal_distance`` metric existed stay readable (their ``arrived``
follows from the outcome; the distance columns read n/a).

Workers are processes of the ``spawn`` start method (pybullet forks badly, see NOTES-pybullet); each run
builds its own physics client. Ray is an optional executor (``pip install gridnav_bullet[ray]``).
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal, TextIO

import yaml

from .errors import BadInput
from .generate import load_scene_ref
from .params import parse_params, require
from .selection import parse_seeds, scene_label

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
Executor = Literal["process", "ray"]


# ----------------------------------------------------------------------------------------------------------
# The spec
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Variant:
    """A named bundle of overrides (e.g. a component with its parameters): one value of the variants axis."""

    label: str
    set: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        require(bool(self.label) and "/" not in self.label, "label", "must be a non-empty name without '/'")


@dataclass(frozen=True)
class SweepSpec:
    """name: the sweep's name. scenes: scene references (names, files, office:<seed>). seeds: a list or a
    string like "0-4". set: overrides for every run ({dotted.key: value}). grid: {dotted.key: [values]}, the
    product of which is swept. regimes: {name: {dotted.key: value}}, named bundles of overrides (e.g. a
    localization error regime), one more axis and the column ``regime``. variants: named override bundles
    as a list, one more axis. group_by: the summary's grouping columns (default: every grid key, plus
    "regime" and "variant" when there are any). record: write logs."""

    name: str
    scenes: tuple[str, ...]
    seeds: Any = (0,)
    set: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, Any] = field(default_factory=dict)
    regimes: dict[str, Any] = field(default_factory=dict)
    variants: tuple[Variant, ...] = ()
    group_by: tuple[str, ...] | None = None
    record: bool = True

    def __post_init__(self) -> None:
        require(bool(self.name), "name", "must not be empty")
        require(len(self.scenes) > 0, "scenes", "give at least one scene")
        for key, values in self.grid.items():
            require(isinstance(key, str) and bool(key), "grid", "keys are dotted scene keys")
            require(
                isinstance(values, list) and len(values) > 0,
                "grid",
                f"{key}: give a non-empty list of values",
            )
        for name, bundle in self.regimes.items():
            require(
                isinstance(name, str) and bool(name) and "/" not in name,
                "regimes",
                f"{name!r}: a regime's name is a non-empty string without '/'",
            )
            if not (isinstance(bundle, dict) and all(isinstance(k, str) and k for k in bundle)):
                raise BadInput(None, f"regimes.{name}", "is a mapping of dotted scene keys to values")
        labels = [v.label for v in self.variants]
        require(len(labels) == len(set(labels)), "variants", "labels must be unique")
        require(len(set(self.scenes)) == len(self.scenes), "scenes", "are listed twice")
        if self.group_by is not None:
            known = {"scene", "variant", "regime", *self.grid}
            bad = [g for g in self.group_by if g not in known]
            require(not bad, "group_by", f"unknown column(s) {bad}; choose from {sorted(known)}")

    def seed_list(self) -> list[int]:
        if isinstance(self.seeds, str):
            return parse_seeds(self.seeds, source=None, field="seeds")
        ok = isinstance(self.seeds, list | tuple) and self.seeds
        if not ok or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in self.seeds):
            raise BadInput(None, "seeds", "a list of integers >= 0 or a range like 0-4")
        return sorted(set(self.seeds))

    def grouping(self) -> tuple[str, ...]:
        if self.group_by is not None:
            return self.group_by
        return (*self.grid, *(("regime",) if self.regimes else ()), *(("variant",) if self.variants else ()))


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec file; BadInput naming the file and the field."""
    path = Path(path)
    src = str(path)
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BadInput(src, None, "sweep spec does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BadInput(src, None, f"cannot read the sweep spec ({exc})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise BadInput(src, f"line {mark.line + 1}" if mark else None, "invalid YAML") from None
    return spec_from_dict(raw, source=src)


def spec_from_dict(raw: Any, *, source: str = "<code>") -> SweepSpec:
    if not isinstance(raw, dict):
        raise BadInput(source, None, "a sweep spec is a mapping (name, scenes, seeds, set, grid, ...)")
    try:
        spec = parse_params(SweepSpec, raw)
        spec.seed_list()
    except BadInput as exc:
        raise exc.located(source) from None
    return spec


# ----------------------------------------------------------------------------------------------------------
# Runs
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep: picklable, for the workers. values: the grid values (and variant) of this run."""

    run_id: str
    scene: str
    seed: int
    overrides: dict[str, Any]
    values: dict[str, Any]
    out_dir: str
    record: bool


def _value_text(v: Any) -> str:
    return json.dumps(v) if not isinstance(v, str) else v


def expand(spec: SweepSpec, out_dir: Path) -> list[RunTask]:
    """Every run of the spec, in a stable order (scene, grid values, regime, variant, seed). A regime's
    overrides come after the grid's, a variant's after the regime's."""
    keys = list(spec.grid)
    regimes: list[str | None] = [*spec.regimes] or [None]
    variants = spec.variants or (None,)
    combos = itertools.product(
        spec.scenes, itertools.product(*(spec.grid[k] for k in keys)), regimes, variants
    )
    tasks = []
    for scene, combo, regime, variant in combos:
        values: dict[str, Any] = dict(zip(keys, combo, strict=True))
        overrides = {**spec.set, **values}
        parts = [scene_label(scene), *(f"{k}={_value_text(v)}" for k, v in values.items())]
        if regime is not None:
            overrides.update(spec.regimes[regime])
            values["regime"] = regime
            parts.append(regime)
        if variant is not None:
            overrides.update(variant.set)
            values["variant"] = variant.label
            parts.append(variant.label)
        overrides = _types_first(overrides)
        for seed in spec.seed_list():
            run_id = "-".join([*parts, f"seed{seed}"]).replace("/", "_").replace(" ", "")
            tasks.append(RunTask(run_id, scene, seed, overrides, dict(values), str(out_dir), spec.record))
    return tasks


def _types_first(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """The overrides with "stack" and every "<kind>.type" first: a scene override of a component's type
    drops that component's earlier parameters, and a YAML mapping has no order to rely on."""
    first = {k: v for k, v in overrides.items() if k == "stack" or k.endswith(".type") or "." not in k}
    return {**first, **{k: v for k, v in overrides.items() if k not in first}}


def validate_tasks(spec: SweepSpec, tasks: Sequence[RunTask], source: str) -> None:
    """Load every distinct (scene, overrides) once, so a typo fails before any run starts, naming the field
    of the spec it came from."""
    seen: set[str] = set()
    for task in tasks:
        key = json.dumps([task.scene, task.overrides], sort_keys=True, default=str)
        if key in seen:
            continue
        seen.add(key)
        try:
            load_scene_ref(task.scene, task.overrides)
        except BadInput as exc:
            raise BadInput(source, _spec_field(spec, task, exc), f"{task.scene}: {exc.line()}") from None


def _spec_field(spec: SweepSpec, task: RunTask, exc: BadInput) -> str:
    f = exc.field or ""
    for key in spec.grid:
        if f == key or f.startswith(key + ".") or key.startswith(f + ".") and f:
            return f"grid.{key}"
    regime = task.values.get("regime")
    for key in spec.regimes.get(regime, {}) if regime is not None else ():
        if f == key or f.startswith(key + ".") or (f and key.startswith(f + ".")):
            return f"regimes.{regime}.{key}"
    for v in spec.variants:
        if any(f == k or f.startswith(k + ".") or (f and k.startswith(f + ".")) for k in v.set):
            return f"variants.{v.label}"
    for key in spec.set:
        if f == key or f.startswith(key + ".") or (f and key.startswith(f + ".")):
            return f"set.{key}"
    return "scenes"


def result_path(out_dir: Path, run_id: str) -> Path:
    return out_dir / "runs" / f"{run_id}.json"


def execute_task(task: RunTask) -> dict[str, Any]:
    """Run one task (in a worker): the run, its log in DIR/logs, its result JSON in DIR/runs (written last,
    atomically: a JSON that exists is a finished run). A run that raises is recorded as aborted."""
    from .runner import run

    out = Path(task.out_dir)
    log_path = out / "logs" / f"{task.run_id}.mcap" if task.record else None
    row: dict[str, Any] = {"run_id": task.run_id, "scene": task.scene, "seed": task.seed, **task.values}
    row["goal_tolerance"] = None
    try:
        scene = load_scene_ref(task.scene, task.overrides)
        row["goal_tolerance"] = scene.body.goal_tolerance
        result = run(scene, seed=task.seed, log_path=log_path, record=task.record, overwrite=True)
        metrics = asdict(result.metrics)
        row.update(outcome=result.outcome, reason=result.reason)
    except Exception as exc:  # a crash is a result of the sweep, not the end of it
        from .runner import RunMetrics

        metrics = asdict(RunMetrics())
        row.update(outcome="aborted", reason=f"{type(exc).__name__}: {exc}")
    row["arrived"] = arrived(row)
    row.update({k: metrics[k] for k in METRIC_COLUMNS})
    for k in ("min_clearance", "goal_distance"):
        row[k] = row[k] if math.isfinite(row[k]) else None
    row["log"] = str(log_path.relative_to(out)) if log_path is not None and log_path.exists() else ""
    path = result_path(out, task.run_id)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(row, allow_nan=False, default=str), encoding="utf-8")
    os.replace(tmp, path)
    return row


#: runs per worker process before the pool replaces it (bounds any slow leak of a long sweep; a new worker
#: costs about a second of imports, so it should be rare)
WORKER_RUNS = 64


def _run_processes(tasks: Sequence[RunTask], workers: int) -> Iterator[dict[str, Any]]:
    if workers == 1:
        for t in tasks:
            yield execute_task(t)
        return
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(processes=workers, maxtasksperchild=WORKER_RUNS) as pool:
        yield from pool.imap_unordered(execute_task, tasks, chunksize=1)


def _run_ray(tasks: Sequence[RunTask], workers: int) -> Iterator[dict[str, Any]]:
    try:
        import ray
    except ImportError:
        raise BadInput(
            "--executor", None, "ray is not installed; pip install 'gridnav_bullet[ray]' or use process"
        ) from None
    ray.init(num_cpus=workers, include_dashboard=False, ignore_reinit_error=True)
    try:
        remote = ray.remote(execute_task)
        pending = [remote.remote(t) for t in tasks]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        ray.shutdown()


EXECUTORS: dict[str, Callable[[Sequence[RunTask], int], Iterator[dict[str, Any]]]] = {
    "process": _run_processes,
    "ray": _run_ray,
}


# ----------------------------------------------------------------------------------------------------------
# Progress
# ----------------------------------------------------------------------------------------------------------


class Progress:
    """A one-line progress bar with ETA on a stream (redrawn in place on a terminal, one line per run
    otherwise). ETA = elapsed / done * remaining, over the runs done in this session."""

    def __init__(self, total: int, stream: TextIO | None = None, width: int = 28) -> None:
        self.total, self.done, self.width = total, 0, width
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def update(self, row: Mapping[str, Any]) -> None:
        self.done += 1
        self.stream.write(("\r" if self.tty else "") + self.line(row) + ("" if self.tty else "\n"))
        self.stream.flush()

    def line(self, row: Mapping[str, Any]) -> str:
        elapsed = time.perf_counter() - self.t0
        frac = self.done / self.total if self.total else 1.0
        eta = elapsed / self.done * (self.total - self.done) if self.done else math.nan
        bar = "#" * int(round(frac * self.width))
        return (
            f"[{bar:<{self.width}}] {self.done}/{self.total} {100 * frac:3.0f}% "
            f"elapsed {_clock(elapsed)} ETA {_clock(eta)} | {row['run_id']}: {row['outcome']}"
        )

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "--:--"
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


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
    exceeds the scene's goal tolerance (m; 0 when the truth was within it), and the runs with a contact.
    Distances are NaN for result
    files written before the goal_distance metric existed."""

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


def columns(spec: SweepSpec) -> list[str]:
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


def markdown(spec: SweepSpec, rows: Sequence[Mapping[str, Any]]) -> str:
    """results.md: the summary by group, then every run."""
    group_by = spec.grouping() or ("scene",)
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
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Runs", ""]
    cols = [c for c in columns(spec) if c not in ("run_id", "log", "wall_time")]
    lines += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c)) for c in cols) + " |")
    return "\n".join(lines) + "\n"


def load_rows(out_dir: Path, tasks: Sequence[RunTask]) -> list[dict[str, Any]]:
    """The finished runs' JSON rows in task order."""
    rows = []
    for t in tasks:
        p = result_path(out_dir, t.run_id)
        if p.is_file():
            rows.append(json.loads(p.read_text(encoding="utf-8")))
    return rows


# ----------------------------------------------------------------------------------------------------------
# The sweep
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepReport:
    """What :func:`run_sweep` did: runs in the spec, runs executed now, runs skipped (finished before),
    the wall time (s) of this session, and the table files."""

    total: int
    executed: int
    skipped: int
    wall_time: float
    results_csv: Path
    results_md: Path
    rows: tuple[dict[str, Any], ...]


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    workers: int = 1,
    executor: str = "process",
    resume: bool = False,
    source: str = "<code>",
    progress: TextIO | None = None,
) -> SweepReport:
    """Run every unfinished run of ``spec`` into ``out_dir`` and write results.csv and results.md.

    Without ``resume`` an out_dir that already holds results of this spec is refused (BadInput), so a
    sweep never mixes in stale runs by accident."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise BadInput("--workers", None, f"must be an integer >= 1, got {workers!r}")
    if executor not in EXECUTORS:
        raise BadInput(
            "--executor", None, f"unknown executor {executor!r}; available: {', '.join(EXECUTORS)}"
        )
    out = Path(out_dir)
    tasks = expand(spec, out)
    ids = [t.run_id for t in tasks]
    if len(set(ids)) != len(ids):
        raise BadInput(source, "grid", "two runs get the same id; make the grid values distinct")
    finished = {t.run_id for t in tasks if result_path(out, t.run_id).is_file()}
    if finished and not resume:
        raise BadInput(str(out), None, f"holds {len(finished)} finished runs of this sweep; use --resume")
    todo = [t for t in tasks if t.run_id not in finished]
    validate_tasks(spec, todo, source)
    for sub in ("runs", "logs"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    bar = Progress(len(todo), progress)
    if todo:
        for row in EXECUTORS[executor](todo, min(workers, len(todo))):
            bar.update(row)
        bar.close()
    wall = time.perf_counter() - t0
    rows = load_rows(out, tasks)
    csv_path, md_path = out / "results.csv", out / "results.md"
    write_csv(rows, columns(spec), csv_path)
    md_path.write_text(markdown(spec, rows), encoding="utf-8")
    return SweepReport(len(tasks), len(todo), len(finished), wall, csv_path, md_path, tuple(rows))


# ----------------------------------------------------------------------------------------------------------
# The headline plot
# ----------------------------------------------------------------------------------------------------------


def plot_headline(
    results_csv: str | Path, out_png: str | Path, *, x: str | None = None, line: str = "stack"
) -> Path:
    """Three panels against ``x``, one line per value of ``line`` (default the stack): the rate of runs
    that reached the goal and the rate that arrived (each with its Wilson 95 % interval), and the mean
    contacts. ``x`` defaults to the column ``regime`` when the file has one (categories in the file's
    order), else the noisy localizer's error level ``localizer.level`` (m, numeric). Returns out_png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(results_csv)
    rows = _read_results(path)
    x = x if x is not None else ("regime" if "regime" in rows[0] else "localizer.level")
    for col in (x, line, "outcome", "contacts"):
        if col not in rows[0]:
            raise BadInput(str(path), col, f"no such column; columns: {', '.join(rows[0])}")
    positions, ticks = _x_positions(rows, x)
    fig, (ax_r, ax_a, ax_c) = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    labels = list(dict.fromkeys(r[line] for r in rows))
    for i, label in enumerate(labels):
        groups = summarize(sorted((r for r in rows if r[line] == label), key=lambda r: positions[r[x]]), [x])
        # lines side by side by a little, so equal intervals do not hide each other
        shift = (i - (len(labels) - 1) / 2) * (0.08 if ticks else 0.0)
        xs = [positions[g.key[0]] + shift for g in groups]
        for ax, rate, lo, hi in (
            (ax_r, [g.rate for g in groups], [g.ci_low for g in groups], [g.ci_high for g in groups]),
            (
                ax_a,
                [g.arrived_rate for g in groups],
                [g.arrived_ci_low for g in groups],
                [g.arrived_ci_high for g in groups],
            ),
        ):
            err = [
                [100 * max(0.0, r - low) for r, low in zip(rate, lo, strict=True)],
                [100 * max(0.0, high - r) for r, high in zip(rate, hi, strict=True)],
            ]
            ax.errorbar(xs, [100 * r for r in rate], yerr=err, marker="o", capsize=3, label=f"{line} {label}")
        ax_c.plot(xs, [g.mean_contacts for g in groups], marker="o", label=f"{line} {label}")
    xlabel = x if ticks else f"{x} (m)"
    ax_r.set(xlabel=xlabel, ylabel="runs (%)", ylim=(-5, 105), title="reached (truth within tolerance)")
    ax_a.set(xlabel=xlabel, ylabel="runs (%)", ylim=(-5, 105), title="arrived (stopped at the believed goal)")
    ax_c.set(xlabel=xlabel, ylabel="contact steps per run", title="contacts (mean)")
    top = max(1.0, ax_c.get_ylim()[1])
    ax_c.set_ylim(-0.05 * top, top)  # zero stays visible, and no negative scale when no run had a contact
    for ax in (ax_r, ax_a, ax_c):
        if ticks:
            ax.set_xticks(range(len(ticks)), ticks, rotation=30, ha="right")
        ax.grid(alpha=0.3)
        ax.legend()
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def _read_results(path: Path) -> list[dict[str, str]]:
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except FileNotFoundError:
        raise BadInput(str(path), None, "results file does not exist") from None
    if not rows:
        raise BadInput(str(path), None, "has no runs")
    return rows


def _x_positions(rows: Sequence[Mapping[str, str]], x: str) -> tuple[dict[str, float], list[str]]:
    """Each value of column x -> its plot position, and the tick labels: numbers are their own position
    (no labels); any other text makes the column categorical, in the file's order."""
    values = list(dict.fromkeys(r[x] for r in rows))
    try:
        return {v: float(v) for v in values}, []
    except ValueError:
        return {v: float(i) for i, v in enumerate(values)}, values
