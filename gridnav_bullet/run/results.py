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
    """What :func:`run` returns: the outcome (one of OUTCOMES) with its reason, the metrics and the log."""

    scene: str
    seed: int
    stack: str
    outcome: str
    reason: str
    metrics: RunMetrics
    log_path: Path | None
    components: dict[str, str] = field(default_factory=dict)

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
        "gridnav_bullet": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mcap": getattr(mcap, "__version__", "unknown"),
        "pybullet": pybullet_version(),
        "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }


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
