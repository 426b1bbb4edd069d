"""The scene's top-level fields and sections as validated dataclasses: the world, the prior map, the events, the
rates, the robot (its ``drive`` and ``lidar`` are checked by :mod:`gridnav_bullet.robot_params`) and the body of
the scene (:class:`SceneBody`). Components are kept as dicts and validated by their factories. Nothing here
reads a file or imports the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ..interfaces import GOAL_TOLERANCE
from ..params import require
from ..scoring import ScoringSpec
from ..stack.recovery_list import RecoveryEntry
from .presets import STACKS
from .prior import PriorNoise

Rect = tuple[float, float, float, float]

#: the event types that put a box into the world (the rest are faults)
SPAWNS = ("spawn_obstacle", "moving_obstacle")
#: the fault types, in the order error messages list them; the simulator's fault table
#: (:data:`gridnav_bullet.sim.faults.FAULTS`) has one handler for each
FAULT_TYPES = (
    "lidar_blackout",
    "beam_dropout",
    "spurious_returns",
    "wheel_slip",
    "odometry_bias",
    "kidnap",
    "push",
)


@dataclass(frozen=True)
class Obstacle:
    """An axis-aligned box in the world. rect: (x_min, y_min, x_max, y_max) m. name: a label for the
    scene's reader. known: drawn in the robot's prior map. height: m (None = the world's wall
    height)."""

    rect: tuple[float, float, float, float]
    name: str = ""
    known: bool = True
    height: float | None = None

    def __post_init__(self) -> None:
        _check_rect(self.rect, "rect")


@dataclass(frozen=True)
class WorldSpec:
    """bounds: (x_min, y_min, x_max, y_max) m of the scene; optional when a map is given (its extent) or an
    sdf world (its solids, the start and the goal, 1 m around). walls: rectangles
    (all known). obstacles: furniture, possibly unknown to the robot. map: a ROS map_server YAML whose
    occupied cells become walls ("shared:maps/..." resolves to the shared folder). map_occupied: a map cell
    of at least this probability is a wall in the world. wall_height (m): the height of the walls (and of
    obstacles without their own). solver_iterations:
    pybullet's constraint-solver iterations per physics step (its default, 50; fewer are cheaper but let
    the wheels slip more, see docs/simulation.md). sdf: a Gazebo world file (SDF, plain or gzipped; relative
    to the scene file's folder, or "shared:..."), whose static box, cylinder and sphere models join the world
    and the maps (docs/barn.md). sdf_skip_unsupported: leave out (and list in the log's metadata) the models
    of that file the loader cannot build, instead of refusing the file. sdf_known: the file's models are
    drawn in the robot's prior map."""

    bounds: tuple[float, float, float, float] | None = None
    walls: tuple[tuple[float, float, float, float], ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    map: str | None = None
    map_occupied: float = 0.65
    wall_height: float = 0.6
    solver_iterations: int = 50
    sdf: str | None = None
    sdf_skip_unsupported: bool = False
    sdf_known: bool = True

    def __post_init__(self) -> None:
        if self.bounds is not None:
            _check_rect(self.bounds, "bounds")
        for i, w in enumerate(self.walls):
            _check_rect(w, f"walls[{i}]")
        require(self.wall_height > 0, "wall_height", "must be positive")
        require(
            isinstance(self.solver_iterations, int) and self.solver_iterations >= 1,
            "solver_iterations",
            "must be an integer >= 1",
        )
        require(0 < self.map_occupied <= 1, "map_occupied", "must be within (0, 1]")
        require(
            self.bounds is not None or self.map is not None or self.sdf is not None,
            "bounds",
            "give bounds, a map or an sdf world",
        )


@dataclass(frozen=True)
class PriorSpec:
    """The map the robot is given: ground truth rasterized at ``resolution`` (m), obstacles with known: false
    left out, then ``noise`` (see prior.PriorNoise).

    resolution (m): the robot's map cell edge. noise: the synthetic SLAM error and outdated furniture of
    that map (prior.PriorNoise; zero = the clean map)."""

    resolution: float = 0.05
    noise: PriorNoise = PriorNoise()

    def __post_init__(self) -> None:
        require(self.resolution > 0, "resolution", "must be positive")
        require(self.resolution <= 1.0, "resolution", "must be at most 1 m per cell")


@dataclass(frozen=True)
class EventSpec:
    """A scheduled event, with exactly one trigger (at_time or when_near).

    type: spawn_obstacle or moving_obstacle (a box appears in the world, not in the robot's map) or a
    fault (docs/faults.md). at_time (s): fire at this simulated time. when_near: (x, y) m, fire when the
    TRUE pose first comes within ``distance`` of this point. distance (m): that radius. rect: the obstacle
    (x_min, y_min, x_max, y_max) m. velocity: (vx, vy) m/s for a moving obstacle; for push, the force
    (fx, fy) N. duration: s for faults. value: the fault's magnitude. pose: (x, y, theta) the robot is
    moved to by a kidnap. name: how the event's messages call it ("" = its type or index)."""

    type: str
    at_time: float | None = None
    when_near: tuple[float, float] | None = None
    distance: float = 1.5
    rect: tuple[float, float, float, float] | None = None
    velocity: tuple[float, float] | None = None
    duration: float = 0.0
    value: float = 0.0
    pose: tuple[float, float, float] | None = None
    name: str = ""

    def __post_init__(self) -> None:
        require(
            self.type in EVENT_TYPES,
            "type",
            f"unknown event {self.type!r}; available: {', '.join(EVENT_TYPES)}",
        )
        require(
            (self.at_time is None) != (self.when_near is None),
            "at_time",
            "give exactly one of at_time, when_near",
        )
        require(self.at_time is None or self.at_time >= 0, "at_time", "must be >= 0")
        require(self.distance > 0, "distance", "must be positive")
        require(self.duration >= 0, "duration", "must be >= 0")
        if self.type in SPAWNS:
            require(self.rect is not None, "rect", f"a {self.type} needs a rect")
        if self.rect is not None:
            _check_rect(self.rect, "rect")
        if self.type == "moving_obstacle":
            require(self.velocity is not None, "velocity", "a moving_obstacle needs a velocity")
        if self.type == "kidnap":
            require(self.pose is not None, "pose", "a kidnap needs the pose the robot is moved to")


#: every event type: the spawns, then the faults of the fault table (faults.py)
EVENT_TYPES = (*SPAWNS, *FAULT_TYPES)


@dataclass(frozen=True)
class RatesSpec:
    """Loop rates (Hz). The control and lidar rates must divide the physics rate.

    physics (Hz): pybullet steps per simulated second. control (Hz): controller and safety steps per
    second. lidar (Hz): scans per second, one every control / lidar control steps (this, not
    robot.lidar.rate, schedules the scans)."""

    physics: float = 240.0
    control: float = 20.0
    lidar: float = 10.0

    def __post_init__(self) -> None:
        for name in ("physics", "control", "lidar"):
            require(getattr(self, name) > 0, name, "must be positive")
        require(_divides(self.control, self.physics), "control", "must divide the physics rate")
        require(_divides(self.lidar, self.control), "lidar", "must divide the control rate")


@dataclass(frozen=True)
class RobotSpec:
    """urdf: a path (relative ones as scene.loader.resolve_path finds them: the scene's folder, then the
    working directory; urdf/diffbot.urdf falls back to the package's own). drive: the drive's limits and
    wheel-odometry error (robot_params.DriveParams). lidar: the simulated lidar (robot_params.LidarParams)."""

    urdf: str = "urdf/diffbot.urdf"
    drive: dict[str, Any] = field(default_factory=dict)
    lidar: dict[str, Any] = field(default_factory=dict)


def _divides(a: float, b: float) -> bool:
    q = b / a
    return abs(q - round(q)) < 1e-9 and round(q) >= 1


def _check_rect(r: Sequence[float], name: str) -> None:
    require(len(r) == 4, name, "a rectangle is [x_min, y_min, x_max, y_max]")
    require(all(math.isfinite(v) for v in r), name, "must be finite")
    require(r[2] > r[0] and r[3] > r[1], name, f"needs x_max > x_min and y_max > y_min, got {list(r)}")


# ----------------------------------------------------------------------------------------------------------
# The scene
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SceneBody:
    """The validated top-level fields of a scene (components are kept as dicts and validated by their
    factories).

    name: the scene's name; logs go to logs/<name>/. world: what the simulated world holds. start: (x, y,
    theta) the true start pose; the localizer starts from it. goal: (x, y) or (x, y, theta). description: free
    text. seed: the run seed; every random stream (prior noise, lidar, odometry, localizer, ...) derives from
    it. stack: the component preset (``STACKS``). goal_tolerance (m): reached = the TRUE pose within this
    distance when the controller finishes (interfaces.goal_radius). time_limit (s): simulated time before the
    outcome is ``timeout``. stop_on_collision: end the run (outcome ``collision``) at the first contact.
    register_map_updates: a replan adds the scan to the map from the pose near the estimate where it fits the
    prior map (false: from the estimate, as the paper does). free_prior_after: 0 = the prior map's obstacles
    stay whatever the lidar sees; n > 0 = a prior obstacle cell that replans' scans saw through n times, with
    no end point beside it, is freed (an outdated map's moved furniture; stack/map_update.py). recovery: the stack's recovery list, in order
    (stack/recovery.py; a list replaces the stack's, a mapping edits it; docs/scenes.md). prior: the map the robot is
    given. robot: the robot's body, drive and lidar. rates: the loop rates. events: scheduled obstacles and
    faults. expect: the outcome the scenario matrix expects. localizer, planner, controller, refiner: the
    components, ``{type: NAME, ...parameters}`` (registry.py). safety: the safety monitor
    (safety.SafetyParams). scoring: the benchmark scores the run record carries (scoring.ScoringSpec;
    none by default)."""

    name: str
    world: WorldSpec
    start: tuple[float, float, float]
    goal: tuple[float, float] | tuple[float, float, float]
    description: str = ""
    seed: int = 0
    stack: str = "baseline"
    goal_tolerance: float = GOAL_TOLERANCE
    time_limit: float = 120.0
    stop_on_collision: bool = True
    register_map_updates: bool = True
    free_prior_after: int = 0
    prior: PriorSpec = PriorSpec()
    robot: RobotSpec = RobotSpec()
    rates: RatesSpec = RatesSpec()
    events: tuple[EventSpec, ...] = ()
    expect: str = "reached"
    localizer: dict[str, Any] = field(default_factory=dict)
    planner: dict[str, Any] = field(default_factory=dict)
    controller: dict[str, Any] = field(default_factory=dict)
    refiner: dict[str, Any] = field(default_factory=dict)
    safety: dict[str, Any] = field(default_factory=dict)
    recovery: tuple[RecoveryEntry, ...] = ()
    scoring: ScoringSpec = ScoringSpec()

    def __post_init__(self) -> None:
        require(bool(self.name), "name", "must not be empty")
        require(
            self.stack in STACKS, "stack", f"unknown stack {self.stack!r}; available: {', '.join(STACKS)}"
        )
        require(self.goal_tolerance > 0, "goal_tolerance", "must be positive")
        require(self.time_limit > 0, "time_limit", "must be positive")
        require(
            isinstance(self.free_prior_after, int)
            and not isinstance(self.free_prior_after, bool)
            and self.free_prior_after >= 0,
            "free_prior_after",
            f"must be a whole number >= 0, got {self.free_prior_after!r}",
        )
        require(len(self.goal) in (2, 3), "goal", "is [x, y] or [x, y, theta]")
        require(
            self.expect in ("reached", "no_path", "stuck", "any"), "expect", "reached, no_path, stuck or any"
        )
        require(self.seed >= 0, "seed", "must be >= 0")
