"""The one JSON record of a run, shared by ``gridnav run --json`` and ``gridnav play --json``.

Both commands build it with :func:`report_dict`, from a :class:`RunReport`: ``run`` from the result it
just computed, ``play`` from the log's outcome record (the runner's own figures, written when the run
finished). A log without an outcome record (the run was killed) gives the figures its topics hold
(analysis.summary) and ``None`` for what only the runner counted. Floats are rounded to
:data:`REPORT_DECIMALS` decimals; non-finite values are ``None``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..recording.reader import RunLog
    from ..run.runner import RunResult

#: decimals of every float in the record (0.1 mm, 0.1 ms)
REPORT_DECIMALS = 4
#: component kinds named in the record, in this order
COMPONENT_KINDS = ("refiner", "planner", "controller", "localizer")


@dataclass(frozen=True)
class RunReport:
    """One run's record. Times in s, lengths in m; contacts: physics steps in contact; loc_error_*: the
    estimate's position error against the truth; None where the source holds no value."""

    scene: str
    seed: int | None
    stack: str
    outcome: str
    reason: str
    log: str | None
    sim_time: float | None
    path_length: float | None
    planned_length: float | None
    min_clearance: float | None
    contacts: int | None
    loc_error_mean: float | None
    loc_error_rms: float | None
    loc_error_max: float | None
    heading_error_max: float | None
    commands_issued: int | None
    replans: int | None
    stops: int | None
    components: dict[str, str] = field(default_factory=dict)


#: the metric fields, which come from RunMetrics (run) or the outcome record's "metrics" (play)
METRIC_FIELDS = tuple(f.name for f in fields(RunReport))[6:-1]


def _clean(value: Any) -> Any:
    if isinstance(value, bool) or value is None:
        return value
    if isinstance(value, float):
        return round(value, REPORT_DECIMALS) if math.isfinite(value) else None
    return value


def report_dict(report: RunReport) -> dict[str, Any]:
    """The JSON-ready record: every field of RunReport in order, floats rounded, non-finite as None."""
    out = {f.name: _clean(getattr(report, f.name)) for f in fields(RunReport)}
    out["components"] = dict(report.components)
    return out


def report_from_result(result: RunResult) -> RunReport:
    """The record of a run just finished."""
    m = result.metrics
    metrics = {name: getattr(m, name) for name in METRIC_FIELDS}
    return RunReport(
        scene=result.scene,
        seed=int(result.seed),
        stack=result.stack,
        outcome=result.outcome,
        reason=result.reason,
        log=str(result.log_path) if result.log_path is not None else None,
        components={k: result.components[k] for k in COMPONENT_KINDS if k in result.components},
        **metrics,
    )


def _seed(text: str) -> int | None:
    try:
        return int(text)
    except (TypeError, ValueError):
        return None


def _metrics_from_topics(log: RunLog) -> dict[str, Any]:
    """What the topics of a log without an outcome record say, in the runner's definitions."""
    import numpy as np

    from .summary import localization_errors, summarize

    s = summarize(log)
    err = localization_errors(log).position
    return {
        "sim_time": float(log.pose_true.t[-1]) if len(log.pose_true) else None,
        "path_length": s.path_length,
        "planned_length": s.planned_length,
        "min_clearance": s.min_clearance,
        "contacts": None,  # the runner counts physics steps; the log holds control steps only
        "loc_error_mean": float(np.mean(err)) if len(err) else None,
        "loc_error_rms": s.position_error_rms,
        "loc_error_max": s.position_error_max,
        "heading_error_max": s.heading_error_max,
        "commands_issued": s.commands_issued,
        "replans": s.replans,
        "stops": None,  # the runner's count of stops is not in the topics
    }


def report_from_log(log: RunLog) -> RunReport:
    """The record of a logged run: the runner's figures from the outcome record, else from the topics."""
    md = log.metadata
    outcome = log.outcome
    if outcome is not None and isinstance(outcome.get("metrics"), dict):
        recorded = outcome["metrics"]
        metrics = {name: recorded.get(name) for name in METRIC_FIELDS}
    else:
        metrics = _metrics_from_topics(log)
    return RunReport(
        scene=md.get("scene", ""),
        seed=_seed(md.get("seed", "")),
        stack=md.get("stack", ""),
        outcome=str(outcome.get("outcome", "")) if outcome is not None else "unfinished",
        reason=str(outcome.get("reason", "")) if outcome is not None else "no outcome record",
        log=str(log.path),
        components={k: md[k] for k in COMPONENT_KINDS if k in md},
        **metrics,
    )
