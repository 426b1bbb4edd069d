"""One run's figures, computed from the raw topics of its log (never from the runner's own tallies).

Definitions (docs/logging.md repeats them):
- duration: last minus first /pose/true time (s); path_length: sum of the steps between successive TRUE
  positions (m); planned_length: length of the first plan (m).
- replans: number of plans after the first; stops: events of kind "obstacle_stop".
- contacts: number of contact episodes (control steps with contacts > 0 that follow one without);
  contact_steps: control steps with contacts > 0; min_clearance: minimum TRUE body clearance (m).
- localization error: at every /pose/estimate stamp, the distance to the true position (linear interpolation
  of /pose/true when the stamps differ) and the absolute wrapped heading difference; RMS, 95th percentile
  (numpy's linear percentile) and maximum.
- commands_issued: /cmd_vel messages with issued = true; control_steps: all /cmd_vel messages.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..geometry import wrap_angle
from ..recording.reader import PoseSeries, RunLog

#: event kinds counted as stops
STOP_EVENT_KINDS = frozenset({"obstacle_stop"})


@dataclass(frozen=True)
class LocalizationErrors:
    """t: (N,) s at the estimate stamps; position: (N,) m; heading: (N,) rad (absolute, wrapped)."""

    t: np.ndarray
    position: np.ndarray
    heading: np.ndarray


@dataclass(frozen=True)
class RunSummary:
    """The figures of one run (SI units). NaN where the log holds no data for a figure."""

    file: str
    scene: str
    seed: str
    stack: str
    outcome: str
    reason: str
    truncated: bool
    duration: float
    path_length: float
    planned_length: float
    replans: int
    stops: int
    contacts: int
    contact_steps: int
    min_clearance: float
    position_error_rms: float
    position_error_p95: float
    position_error_max: float
    heading_error_rms: float
    heading_error_p95: float
    heading_error_max: float
    commands_issued: int
    control_steps: int

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly: NaN becomes None."""
        return {k: (None if isinstance(v, float) and np.isnan(v) else v) for k, v in asdict(self).items()}


def true_pose_at(truth: PoseSeries, t: np.ndarray) -> np.ndarray:
    """(N, 3) true poses at times t (s): linear interpolation of x, y and of the unwrapped heading."""
    theta = np.unwrap(truth.xyt[:, 2])
    return np.column_stack(
        [
            np.interp(t, truth.t, truth.xyt[:, 0]),
            np.interp(t, truth.t, truth.xyt[:, 1]),
            wrap_angle(np.interp(t, truth.t, theta)),
        ]
    )


def localization_errors(log: RunLog) -> LocalizationErrors:
    """Estimate minus truth at every estimate stamp inside the span of /pose/true."""
    est, truth = log.pose_estimate, log.pose_true
    if len(est) == 0 or len(truth) == 0:
        return LocalizationErrors(np.zeros(0), np.zeros(0), np.zeros(0))
    inside = (est.t >= truth.t[0]) & (est.t <= truth.t[-1])
    t = est.t[inside]
    true_xyt = true_pose_at(truth, t)
    d = est.xyt[inside] - true_xyt
    return LocalizationErrors(t, np.hypot(d[:, 0], d[:, 1]), np.abs(wrap_angle(d[:, 2])))


def _stats(x: np.ndarray) -> tuple[float, float, float]:
    """(RMS, 95th percentile, max) of x, NaN when empty."""
    if len(x) == 0:
        return (float("nan"),) * 3
    return float(np.sqrt(np.mean(x**2))), float(np.percentile(x, 95)), float(np.max(x))


def driven_length(truth: PoseSeries) -> float:
    """Sum of the steps between successive true positions (m)."""
    return float(np.sum(np.hypot(*np.diff(truth.xyt[:, :2], axis=0).T))) if len(truth) > 1 else 0.0


def contact_episodes(contacts: np.ndarray) -> int:
    """Number of runs of consecutive steps with contacts > 0."""
    touching = np.asarray(contacts) > 0
    return int(np.count_nonzero(touching & ~np.concatenate([[False], touching[:-1]])))


def summarize(log: RunLog) -> RunSummary:
    """The figures of one run, from its log's raw topics."""
    outcome = log.outcome or {}
    errors = localization_errors(log)
    pos = _stats(errors.position)
    head = _stats(errors.heading)
    truth = log.pose_true
    return RunSummary(
        file=str(log.path),
        scene=log.metadata.get("scene", ""),
        seed=log.metadata.get("seed", ""),
        stack=log.metadata.get("stack", ""),
        outcome=str(outcome.get("outcome", "unfinished")),
        reason=str(outcome.get("reason", "no outcome record" if log.outcome is None else "")),
        truncated=log.truncated,
        duration=float(truth.t[-1] - truth.t[0]) if len(truth) else float("nan"),
        path_length=driven_length(truth),
        planned_length=float(log.plans[0][1].length) if log.plans else float("nan"),
        replans=max(len(log.plans) - 1, 0),
        stops=sum(e.kind in STOP_EVENT_KINDS for e in log.events),
        contacts=contact_episodes(log.metrics.contacts),
        contact_steps=int(np.count_nonzero(log.metrics.contacts > 0)),
        min_clearance=float(np.min(log.metrics.clearance)) if len(log.metrics) else float("nan"),
        position_error_rms=pos[0],
        position_error_p95=pos[1],
        position_error_max=pos[2],
        heading_error_rms=head[0],
        heading_error_p95=head[1],
        heading_error_max=head[2],
        commands_issued=int(np.count_nonzero(log.cmd.issued)),
        control_steps=len(log.cmd),
    )
