"""What a run is and returns: its outcomes, metrics and result, and the metadata record of its log."""

from __future__ import annotations

import json
import math
import platform
import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import __version__
from ..registry import KINDS, is_builtin
from ..scene import Scene
from ..scene.presets import STACKS
from ..scoring import barn_score, path_length, shortest_route_length, spl

if TYPE_CHECKING:
    from ..sim.session import SimSession

OUTCOMES = ("reached", "collision", "timeout", "no_path", "stuck", "missed", "aborted")


@dataclass(frozen=True)
class RunMetrics:
    """Figures of one run. Times in s, lengths in m. contacts: physics steps with a contact between the
    robot and anything but the floor. loc_error_*: position error of the estimate against the truth.
    goal_distance: the true pose's distance to the goal when the run ended (m; NaN before the robot exists)."""

    sim_time: float = 0.0
    wall_time: float = 0.0
    real_time_factor: float = 0.0
    path_length: float = 0.0
    planned_length: float = 0.0
    min_clearance: float = math.inf
    contacts: int = 0
    loc_error_mean: float = 0.0
    loc_error_rms: float = 0.0
    loc_error_max: float = 0.0
    heading_error_max: float = 0.0
    commands_issued: int = 0
    replans: int = 0
    stops: int = 0
    plan_time: float = 0.0
    goal_distance: float = math.nan


@dataclass(frozen=True)
class RunResult:
    """What :func:`run` returns: the outcome (one of OUTCOMES) with its reason, the metrics and the log;
    scores: the scene's benchmark scores (:func:`run_scores`; empty for a scene without a scoring section)."""

    scene: str
    seed: int
    stack: str
    outcome: str
    reason: str
    metrics: RunMetrics
    log_path: Path | None
    components: dict[str, str] = field(default_factory=dict)
    scores: dict[str, float] = field(default_factory=dict)

    @property
    def reached(self) -> bool:
        return self.outcome == "reached"

    def line(self) -> str:
        m = self.metrics
        clear = f"{m.min_clearance:.2f} m" if math.isfinite(m.min_clearance) else "n/a"
        parts = [
            f"{self.outcome}" + (f" ({self.reason})" if self.reason and not self.reached else ""),
            f"scene {self.scene}",
            f"stack {self.stack}",
            f"seed {self.seed}",
            f"time {m.sim_time:.1f} s",
            f"path {m.path_length:.2f} m",
            f"min clearance {clear}",
            f"contacts {m.contacts}",
            f"loc error mean {m.loc_error_mean:.3f} m max {m.loc_error_max:.3f} m",
            f"replans {m.replans}",
            f"{m.real_time_factor:.0f}x real time",
        ]
        for key, label in (("barn_score", "BARN score"), ("spl", "SPL")):
            v = self.scores.get(key)
            if key in self.scores:
                parts.append(f"{label} {v:.4f}" if v is not None and math.isfinite(v) else f"{label} n/a")
        if self.log_path is not None:
            parts.append(f"log {self.log_path}")
        return " | ".join(parts)


def differing_components(scene: Scene) -> dict[str, str]:
    """{kind: type} of the scene's components that are not its stack's: a refiner, planner or controller
    of another type than the stack preset's, a localizer that is not one of the package's own (the stack
    runs with any of those: scenes, sweeps and the matrix choose it)."""
    preset = STACKS.get(scene.body.stack, {})
    out = {}
    for kind in KINDS:
        name = str(scene.component(kind).get("type", ""))
        own = is_builtin(kind, name) if kind == "localizer" else name == preset.get(kind, {}).get("type")
        if not own:
            out[kind] = name
    return out


def scene_stack_label(scene: Scene, skip: Sequence[str] = ()) -> str:
    """The scene's stack, with each differing component (but those in ``skip``) appended:
    "paper", "paper+controller=mine"."""
    extra = "".join(f"+{k}={t}" for k, t in differing_components(scene).items() if k not in skip)
    return f"{scene.body.stack}{extra}"


def default_log_path(scene: Scene, seed: int, out_dir: Path | None = None) -> Path:
    """logs/<scene>/seed<N>-<stack>-<utc>.mcap, under ``out_dir`` when given (else the current folder);
    <stack> names the components that differ from the stack's (:func:`scene_stack_label`)."""
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S-%f")
    base = Path(out_dir) if out_dir is not None else Path.cwd() / "logs"
    label = re.sub(r"[^\w.+=-]", "_", scene_stack_label(scene))
    return base / scene.name / f"seed{seed}-{label}-{stamp}.mcap"


def run_metadata(
    scene: Scene,
    seed: int,
    stack: str,
    own: Mapping[str, Any],
    comps: Mapping[str, Any],
    session: SimSession,
) -> dict[str, str]:
    """The log's metadata record: the run's identity, its parameters, the initial pose and versions."""
    import mcap
    import pybullet  # noqa: F401

    body = scene.body
    names = {kind: type_name(scene, own, kind, comps) for kind in KINDS}
    return {
        "scene": scene.name,
        "scene_file": scene.source,
        "seed": str(seed),
        "stack": stack,
        **names,
        "parameters": json.dumps({k: scene.component(k) for k in KINDS}, sort_keys=True),
        "rates": json.dumps(asdict(body.rates)),
        "goal": json.dumps(list(body.goal)),
        "goal_tolerance": str(body.goal_tolerance),
        "start": json.dumps(list(body.start)),
        # the pose the localizer is reset with, exact (repr floats): offline replays start from it
        "initial_pose": json.dumps([float(v) for v in session.true_pose().as_array()]),
        "robot_half_extent": json.dumps(list(session.geometry.half_extent)),
        **_sdf_metadata(scene),
        "gridnav_bullet": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mcap": getattr(mcap, "__version__", "unknown"),
        "pybullet": pybullet_version(),
        "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def _sdf_metadata(scene: Scene) -> dict[str, str]:
    """For a scene with a Gazebo world: the file as the scene names it, how many models were built, and
    the models skipped (world.sdf_skip_unsupported) with why; nothing for other scenes."""
    sdf = scene.sdf_world
    if sdf is None:
        return {}
    return {
        "sdf_world": str(scene.body.world.sdf),
        "sdf_models": str(len(sdf.models)),
        "sdf_skipped": json.dumps([{"model": m.name, "reason": m.reason} for m in sdf.skipped]),
    }


def time_to_goal(
    true_xy: Sequence[tuple[float, float]], goal: tuple[float, float], radius: float, dt: float
) -> float:
    """s: the first control step's time (step k at k * dt) at which the true position was within
    ``radius`` of the goal; NaN when it never was."""
    xy = np.asarray(true_xy, dtype=float).reshape(-1, 2)
    inside = np.nonzero(np.hypot(xy[:, 0] - goal[0], xy[:, 1] - goal[1]) <= radius)[0]
    return float(inside[0] * dt) if inside.size else math.nan


def run_scores(
    scene: Scene,
    outcome: str,
    metrics: RunMetrics,
    true_xy: Sequence[tuple[float, float]],
    dt: float,
    inradius: float,
) -> dict[str, float]:
    """The benchmark scores the scene's ``scoring`` section asks for (empty when it has none): success is
    the outcome ``reached``; the time of a success is when the true pose first came within the goal
    tolerance (the BARN Challenge ends its runs there). barn_score with reference_length (m) when a
    reference path is given; spl with shortest_length (m; the grid search at ``inradius`` to within the
    goal tolerance, inf when it finds no route, and then a success's spl is NaN); time_to_goal (s) of a success (docs/barn.md)."""
    spec = scene.body.scoring
    if not spec.defined:
        return {}
    success = outcome == "reached"
    goal = (scene.goal.x, scene.goal.y)
    out: dict[str, float] = {}
    t = time_to_goal(true_xy, goal, scene.body.goal_tolerance, dt) if success else math.nan
    if success and not math.isfinite(t):
        t = metrics.sim_time
    if spec.reference_path:
        length = path_length(spec.reference_path)
        out["barn_score"] = barn_score(success, t, length, spec.optimal_speed, spec.time_clip)
        out["reference_length"] = length
    if spec.spl:
        start = (scene.start.x, scene.start.y)
        shortest = shortest_route_length(
            scene.truth_map(), start, goal, inradius, scene.body.world.map_occupied, scene.body.goal_tolerance
        )
        known = math.isfinite(shortest) or not success  # a failure scores 0 whatever the route
        out["spl"] = spl(success, metrics.path_length, shortest) if known else math.nan
        out["shortest_length"] = shortest
    if success:
        out["time_to_goal"] = t
    return out


def type_name(scene: Scene, own: Mapping[str, Any], kind: str, comps: Mapping[str, Any]) -> str:
    if kind in own:
        return f"{type(comps[kind]).__module__}.{type(comps[kind]).__qualname__}"
    return str(scene.component(kind).get("type", "?"))


def jsonable(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def pybullet_version() -> str:
    try:
        from importlib.metadata import version

        return version("pybullet")
    except Exception:
        return "unknown"
