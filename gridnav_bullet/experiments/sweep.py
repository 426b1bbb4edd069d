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

Ctrl-C (SIGINT to the whole process group) and SIGTERM are the parent's to handle: the workers ignore
SIGINT; the parent stops the pool, whose SIGTERM makes each worker finish its run's log as ``aborted`` and
exit without a traceback, and raises KeyboardInterrupt (``Terminated`` for SIGTERM). An interrupted run
has no result JSON, so ``resume`` runs it again.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, TextIO

from ..analysis.sweep_stats import METRIC_COLUMNS, SCORE_COLUMNS, arrived, columns, markdown, write_csv
from ..errors import BadInput
from ..scene.refs import load_scene_ref
from .spec import RunTask, SweepSpec, expand, validate_tasks


def result_path(out_dir: Path, run_id: str) -> Path:
    return out_dir / "runs" / f"{run_id}.json"


def execute_task(task: RunTask) -> dict[str, Any]:
    """Run one task (in a worker): the run, its log in DIR/logs, its result JSON in DIR/runs (written last,
    atomically: a JSON that exists is a finished run). A run that raises is recorded as aborted."""
    from ..run.runner import run

    out = Path(task.out_dir)
    log_path = out / "logs" / f"{task.run_id}.mcap" if task.record else None
    row: dict[str, Any] = {"run_id": task.run_id, "scene": task.scene, "seed": task.seed, **task.values}
    row["goal_tolerance"] = None
    scene = None
    scores: dict[str, Any] = {}
    try:
        scene = load_scene_ref(task.scene, task.overrides)
        row["goal_tolerance"] = scene.body.goal_tolerance
        result = run(scene, seed=task.seed, log_path=log_path, record=task.record, overwrite=True)
        metrics = asdict(result.metrics)
        scores = result.scores
        row.update(outcome=result.outcome, reason=result.reason)
    except Exception as exc:  # a crash is a result of the sweep, not the end of it
        from ..run.runner import RunMetrics

        metrics = asdict(RunMetrics())
        row.update(outcome="aborted", reason=f"{type(exc).__name__}: {exc}")
        if scene is not None and scene.body.scoring.defined:  # a crashed run of a scored scene scores 0
            spec = scene.body.scoring
            scores = {"spl": 0.0, **({"barn_score": 0.0} if spec.reference_path else {})}
    row["arrived"] = arrived(row)
    row.update({k: metrics[k] for k in METRIC_COLUMNS})
    for k in SCORE_COLUMNS:  # only for scenes that define the score: other rows stay as they were
        if k in scores:
            v = scores[k]
            row[k] = v if v is not None and math.isfinite(v) else None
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


def _ignore_sigint() -> None:
    """A pool worker's initializer: Ctrl-C reaches the whole process group, and only the parent acts on it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _worker_task(task: RunTask) -> dict[str, Any]:
    """:func:`execute_task` in a pool worker. Stopped by the pool (SIGTERM, raised in a run as
    ``Terminated`` once its log is finished as aborted), the worker exits quietly, not with a traceback."""
    try:
        return execute_task(task)
    except KeyboardInterrupt:
        raise SystemExit(1) from None


def _start_pool(workers: int) -> Any:
    """A spawn pool whose workers ignore SIGINT from their first instruction on (an ignored signal stays
    ignored across exec, and Python then installs no KeyboardInterrupt handler); workers that replace
    retired ones ignore it from their initializer on."""
    ctx = multiprocessing.get_context("spawn")
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        return ctx.Pool(processes=workers, maxtasksperchild=WORKER_RUNS, initializer=_ignore_sigint)
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)


def _run_processes(tasks: Sequence[RunTask], workers: int) -> Iterator[dict[str, Any]]:
    if workers == 1:
        for t in tasks:
            yield execute_task(t)
        return
    from ..run.runner import sigterm_as_interrupt

    with sigterm_as_interrupt(), _start_pool(workers) as pool:  # leaving it terminates the workers
        yield from pool.imap_unordered(_worker_task, tasks, chunksize=1)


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
        rows_done = EXECUTORS[executor](todo, min(workers, len(todo)))
        try:
            for row in rows_done:
                bar.update(row)
        finally:  # also on Ctrl-C: the executor stops its workers now, not when it is collected
            rows_done.close()
            bar.close()
    wall = time.perf_counter() - t0
    rows = load_rows(out, tasks)
    csv_path, md_path = out / "results.csv", out / "results.md"
    write_csv(rows, columns(spec, rows), csv_path)
    md_path.write_text(markdown(spec, rows), encoding="utf-8")
    return SweepReport(len(tasks), len(todo), len(finished), wall, csv_path, md_path, tuple(rows))
