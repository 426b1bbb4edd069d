"""Scenes: YAML files (or dicts built in code) that say what the world is, what the robot is given, and which
components drive it.

Resolution order (later wins): package defaults < the named ``stack`` preset < the scene file < ``--set``
overrides. A component entry whose ``type`` differs from the layer below replaces it whole (the parameters of
one planner mean nothing to another); with the same type the parameters merge. The ``recovery`` key is the
stack's recovery list (:mod:`gridnav_bullet.recovery`): a list replaces the layer below's, a mapping edits
it (:mod:`gridnav_bullet.recovery_list`).

Every mistake is a :class:`~gridnav_bullet.errors.BadInput` naming the file and the dotted field. YAML is
always loaded with ``yaml.safe_load``.
"""

from __future__ import annotations

import copy
import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from . import paths
from .errors import BadInput
from .faults import FAULTS, SPAWNS
from .geometry import Pose2
from .grid import OccupancyGrid, load_ros_map, rasterize_rects, resample
from .interfaces import GOAL_TOLERANCE, ComponentContext, RobotGeometry
from .params import parse_params, require
from .prior import PriorNoise, add_noise
from .recovery_list import RecoveryEntry, check_requirements, refuse_legacy, resolve, settings
from .registry import KINDS, create

Rect = tuple[float, float, float, float]

# ----------------------------------------------------------------------------------------------------------
# Stack presets and defaults (each default written once, here)
# ----------------------------------------------------------------------------------------------------------

#: the recoveries of the paper's method and the baseline, in order (recovery.py): a blocked start is waited
#: on for 5 s; an obstacle on the path stops the robot, is mapped and planned around, and so is one that
#: holds a safety stop for 3 s; an obstacle stop held 5 s is backed out of
PAPER_RECOVERY = ["wait_for_start", "replan", "safety_replan", "backup"]

#: Table 3 of the paper: R = 0.5 m, theta_m = 45 deg, K_d = 1, K_r = 0.05, K_o = 1, K_h = 0.1,
#: S_max = 0.5 m/s, N_s = 4, N_c = 1.
STACKS: dict[str, dict[str, Any]] = {
    "baseline": {
        "localizer": {"type": "particle_filter"},
        "refiner": {"type": "threshold"},
        "planner": {"type": "grid_astar"},
        "controller": {"type": "pure_pursuit"},
        "recovery": PAPER_RECOVERY,
    },
    "paper": {
        "localizer": {"type": "particle_filter"},
        "refiner": {"type": "hopfield"},
        "planner": {
            "type": "lattice",
            "s_max": 0.5,
            "full_speed_precision": 0.5,
            "tunnel_margin": 0.05,
            "start_tolerance": 0.2,
        },
        # the safety layer we add to the paper's all-round check at P*R (docs/architecture.md): stop for
        # points in a box 0.45 m ahead of the front face or within 0.5 m of the centre, and only for points
        # that are not already in the map (0.15 m plus twice the estimate's position std)
        "controller": {
            "type": "tunnel",
            "forward_stop_distance": 0.45,
            "min_stop_radius": 0.45,
            "ignore_mapped_within": 0.15,
            "ignore_std_factor": 2.0,
            "slow_twist_angle": 0.2,
            "exit_debounce": 3,
            "max_tunnel_exits": 30,
            "goal_reach": 0.1,
        },
        "recovery": PAPER_RECOVERY,
    },
}
#: the paper's stack with the changes the measurements support under a considerable localization error
#: (docs/control.md): the tunnel is tracked in the odometry frame between nodes, its correction and the
#: replans' start registered on the lidar, obstacle stops confirmed on a registered scan
#: (control/robust_tunnel.py)
STACKS["robust"] = {
    **STACKS["paper"],
    "controller": {**STACKS["paper"]["controller"], "type": "robust_tunnel", "pass_nodes": True},
    # a backup (or forward escape) keeps the flanks clear; two points of the stop zone within 0.1 m of the
    # body are an obstacle (a table leg's corner)
    "safety": {"careful_backup": True, "near_points": 2},
    # the robust stack's recoveries, in order (recovery.py; docs/control.md)
    "recovery": [
        "start_snap",  # a blocked start: plan from the nearest start with clearance within 2 position std
        "wait_for_start",  # still blocked: stand still and plan again every 0.25 s for up to 5 s
        "replan",  # the controller stopped for an obstacle: map the last scan, plan again
        "clear_map",  # a replan without path: clear what the map updates added, plan again (Nav2's)
        "safety_replan",  # a safety stop held 3 s: map the obstacle, plan again
        "backup",  # an obstacle stop held 5 s: back up 0.25 m
        "escape_forward",  # the strip behind blocked: move forward instead
        "lost_drive",  # the localizer lost: drive on the odometry track for up to 3 m, no safety stop
        "relocalize",  # lost, or far from the odometry track: reset where a wide scan match fits
    ],
}

#: both stacks localize with the particle filter (the error is real); scenes and sweeps override it
DEFAULT_LOCALIZER: dict[str, Any] = {"type": "particle_filter"}

#: ``localizer.preset: NAME``: a localization regime, as scene sections merged over the stack and under the
#: scene file (docs/localization.md, "Error regimes"). ``degraded``: a particle filter with 50 particles and
#: 8 beams that believes its odometry is poor (alphas 0.5), updates only every 0.5 m or 0.5 rad whatever
#: its spread, on an outdated map (free-standing furniture moved 0.4 m or missing) with slipping,
#: noisy wheel odometry; its error is about 0.1-0.2 m RMS, correlated over seconds, and it sometimes
#: diverges.
LOCALIZER_PRESETS: dict[str, dict[str, Any]] = {
    "degraded": {
        "localizer": {
            "type": "particle_filter",
            "particles": 50,
            "max_beams": 8,
            "motion": {"alpha1": 0.5, "alpha2": 0.5, "alpha3": 0.5, "alpha4": 0.5},
            "update_min_d": 0.5,
            "update_min_a": 0.5,
            "update_max_std": 1.0,
        },
        "prior": {"noise": {"furniture_missing": 0.3, "furniture_shift": 0.4}},
        "robot": {"drive": {"encoder_noise": 0.1, "slip": 0.3}},
    },
}


@dataclass(frozen=True)
class Obstacle:
    """An axis-aligned box in the world. rect: (x_min, y_min, x_max, y_max) m. known: drawn in the robot's
    prior map. height: m (None = the world's wall height)."""

    rect: tuple[float, float, float, float]
    name: str = ""
    known: bool = True
    height: float | None = None

    def __post_init__(self) -> None:
        _check_rect(self.rect, "rect")


@dataclass(frozen=True)
class WorldSpec:
    """bounds: (x_min, y_min, x_max, y_max) m of the scene; optional when a map is given. walls: rectangles
    (all known). obstacles: furniture, possibly unknown to the robot. map: a ROS map_server YAML whose
    occupied cells become walls ("shared:maps/..." resolves to the shared folder). solver_iterations:
    pybullet's constraint-solver iterations per physics step (its default, 50; fewer are cheaper but let
    the wheels slip more, see docs/simulation.md)."""

    bounds: tuple[float, float, float, float] | None = None
    walls: tuple[tuple[float, float, float, float], ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    map: str | None = None
    map_occupied: float = 0.65
    wall_height: float = 0.6
    solver_iterations: int = 50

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
        require(self.bounds is not None or self.map is not None, "bounds", "give bounds or a map")


@dataclass(frozen=True)
class PriorSpec:
    """The map the robot is given: ground truth rasterized at ``resolution`` (m), obstacles with known: false
    left out, then ``noise`` (see prior.PriorNoise)."""

    resolution: float = 0.05
    noise: PriorNoise = PriorNoise()

    def __post_init__(self) -> None:
        require(self.resolution > 0, "resolution", "must be positive")
        require(self.resolution <= 1.0, "resolution", "must be at most 1 m per cell")


@dataclass(frozen=True)
class EventSpec:
    """A scheduled event. type: spawn_obstacle (a box appears in the world, not in the robot's map) or a
    fault (see docs). Trigger: at_time (s) or when the TRUE pose first comes within ``distance`` (m) of
    ``when_near`` (x, y). rect: the obstacle; velocity: (vx, vy) m/s for a moving obstacle; duration: s
    for faults; value: the fault's magnitude."""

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
EVENT_TYPES = (*SPAWNS, *FAULTS)


@dataclass(frozen=True)
class RatesSpec:
    """Loop rates (Hz). The control and lidar rates must divide the physics rate."""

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
    """urdf: path relative to the repository (or absolute). drive and lidar parameters are those of
    robot_params.DriveParams and robot_params.LidarParams."""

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
    factories)."""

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

    def __post_init__(self) -> None:
        require(bool(self.name), "name", "must not be empty")
        require(
            self.stack in STACKS, "stack", f"unknown stack {self.stack!r}; available: {', '.join(STACKS)}"
        )
        require(self.goal_tolerance > 0, "goal_tolerance", "must be positive")
        require(self.time_limit > 0, "time_limit", "must be positive")
        require(len(self.goal) in (2, 3), "goal", "is [x, y] or [x, y, theta]")
        require(
            self.expect in ("reached", "no_path", "stuck", "any"), "expect", "reached, no_path, stuck or any"
        )
        require(self.seed >= 0, "seed", "must be >= 0")


@dataclass(frozen=True, eq=False)
class Scene:
    """A resolved, validated scene. ``data`` is the resolved dict (what the log stores as scene.yaml);
    ``source`` the file it came from ("<code>" for scenes built in code); ``base_dir`` resolves relative paths."""

    body: SceneBody
    data: dict[str, Any]
    source: str = "<code>"
    base_dir: Path = paths.DATA_DIR

    # convenient read-only views
    @property
    def name(self) -> str:
        return self.body.name

    @property
    def seed(self) -> int:
        return self.body.seed

    @property
    def start(self) -> Pose2:
        return Pose2(*self.body.start)

    @property
    def goal(self) -> Pose2:
        g = self.body.goal
        return Pose2(g[0], g[1], g[2] if len(g) == 3 else 0.0)

    def component(self, kind: str) -> dict[str, Any]:
        """The component's scene entry with the parameters the recovery list sets on it (``lost_drive``)."""
        return {**getattr(self.body, kind), **settings(self.body.recovery, kind)}

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.data, sort_keys=False)

    def with_overrides(self, overrides: Sequence[str] | Mapping[str, Any]) -> Scene:
        """A new scene with ``--set``-style overrides ("a.b=value" strings or a {dotted: value} mapping)."""
        raw = copy.deepcopy(self.data)
        return build_scene(raw, source=self.source, base_dir=self.base_dir, overrides=overrides)

    # --- derived maps --------------------------------------------------------------------------------
    def map_path(self) -> Path | None:
        return _resolve_map_path(self.body.world.map, self.base_dir, self.source)

    def truth_source_grid(self) -> OccupancyGrid | None:
        """The ROS map the world is built from (None for rectangle-only scenes)."""
        p = self.map_path()
        return load_ros_map(p) if p is not None else None

    def bounds(self) -> Rect:
        w = self.body.world
        if w.bounds is not None:
            return w.bounds
        g = self.truth_source_grid()
        assert g is not None
        x0, x1, y0, y1 = g.extent
        return (x0, y0, x1, y1)

    def world_rects(self, *, known_only: bool = False) -> list[Rect]:
        w = self.body.world
        rects = list(w.walls)
        rects += [o.rect for o in w.obstacles if o.known or not known_only]
        return rects

    def truth_map(self, resolution: float | None = None) -> OccupancyGrid:
        """The noise-free rasterized ground truth (everything in the world, at the prior's resolution)."""
        return self._raster(known_only=False, resolution=resolution)

    def prior_map(self, rng: np.random.Generator | None = None) -> OccupancyGrid:
        """The map the robot is given: known obstacles only, with the scene's synthetic noise drawn from
        ``rng`` (default: the scene seed's prior stream)."""
        grid = self._raster(known_only=True)
        noise = self.body.prior.noise
        if noise.is_zero:
            return grid
        return add_noise(grid, noise, rng if rng is not None else component_rng(self.seed, "prior"))

    def _raster(self, *, known_only: bool, resolution: float | None = None) -> OccupancyGrid:
        res = resolution or self.body.prior.resolution
        src = self.truth_source_grid()
        rects = self.world_rects(known_only=known_only)
        if src is None:
            return rasterize_rects(rects, res, self.bounds())
        base = resample(src, res)
        if not rects:
            return base
        x0, x1, y0, y1 = base.extent
        return rasterize_rects(rects, res, (x0, y0, x1, y1), base=base.prob)

    # --- components -----------------------------------------------------------------------------------
    def context(
        self, kind: str, robot: RobotGeometry | None = None, seed: int | None = None
    ) -> ComponentContext:
        r = self.body.rates
        return ComponentContext(
            rng=component_rng(self.seed if seed is None else seed, kind),
            robot=robot or RobotGeometry(),
            control_rate=r.control,
            lidar_rate=r.lidar,
            scene_name=self.name,
            goal_tolerance=self.body.goal_tolerance,
        )

    def build(self, kind: str, robot: RobotGeometry | None = None, seed: int | None = None) -> Any:
        """Construct the scene's component of ``kind`` with its own RNG stream."""
        return create(kind, self.component(kind), self.context(kind, robot, seed), source=self.source)


#: fixed stream ids so that each component's RNG depends only on the seed and its role
_STREAMS = {
    "prior": 1,
    "localizer": 2,
    "planner": 3,
    "controller": 4,
    "refiner": 5,
    "robot": 6,
    "lidar": 7,
    "events": 8,
}


def component_rng(seed: int, role: str) -> np.random.Generator:
    """The RNG of one role ("localizer", "lidar", ...) for a run seed: independent streams, reproducible."""
    return np.random.default_rng([int(seed), _STREAMS[role]])


# ----------------------------------------------------------------------------------------------------------
# Loading, merging, overrides
# ----------------------------------------------------------------------------------------------------------


def _load_yaml_file(path: Path) -> Any:
    src = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise BadInput(src, None, "scene file does not exist") from None
    except IsADirectoryError:
        raise BadInput(src, None, "is a directory, not a scene file") from None
    except OSError as exc:
        raise BadInput(src, None, f"cannot read ({exc.strerror})") from None
    if len(raw) > 10_000_000:
        raise BadInput(src, None, "scene file is larger than 10 MB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise BadInput(src, None, "scene file is not UTF-8 text") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        problem = getattr(exc, "problem", None) or "not valid YAML"
        raise BadInput(src, where, f"invalid YAML: {problem}") from None
    except RecursionError:
        raise BadInput(src, None, "YAML nested too deeply") from None
    if _expanded_size(doc, MAX_SCENE_VALUES) > MAX_SCENE_VALUES:
        raise BadInput(
            src, None, f"expands to more than {MAX_SCENE_VALUES} values (YAML aliases repeat too much)"
        )
    return doc


#: the most values (scalars, lists, mappings) a scene file may expand to once its YAML aliases are copied out
MAX_SCENE_VALUES = 1_000_000


def _expanded_size(doc: Any, limit: int) -> int:
    """How many values ``doc`` holds with every shared (aliased) list or mapping counted each time it is
    used; computed on the shared structure (each object once, iteratively), so an alias bomb costs nothing.
    Stops counting past ``limit``."""
    sizes: dict[int, int] = {}
    entered: set[int] = set()
    stack: list[tuple[Any, bool]] = [(doc, False)]
    while stack:
        node, children_done = stack.pop()
        if not isinstance(node, (list, dict)) or (id(node) in sizes and not children_done):
            continue
        kids = list(node.values()) if isinstance(node, dict) else node
        if not children_done:
            if id(node) in entered:  # an alias inside itself: it expands forever
                return limit + 1
            entered.add(id(node))
            stack.append((node, True))
            stack.extend((k, False) for k in kids if isinstance(k, (list, dict)) and id(k) not in sizes)
            continue
        total = 1 + sum(sizes.get(id(k), 1) if isinstance(k, (list, dict)) else 1 for k in kids)
        sizes[id(node)] = min(total, limit + 1)
    return sizes.get(id(doc), 1) if isinstance(doc, (list, dict)) else 1


def _unknown_scene(name: str) -> BadInput:
    """A scene name found neither as a file nor in scenes/: the closest names and the list."""
    names = paths.scene_names()
    bare = {n.split("/")[-1]: n for n in names}
    close = difflib.get_close_matches(name, names, n=1) or [
        bare[c] for c in difflib.get_close_matches(name, list(bare), n=1)
    ]
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return BadInput(
        name,
        None,
        f"no such scene file or name{hint}; names: {', '.join(names)}, office:<seed>, field:<seed>",
    )


def load_scene(path: str | Path, overrides: Sequence[str] | Mapping[str, Any] = ()) -> Scene:
    """Load and validate a scene file (a path, or a bare name from scenes/). ``overrides``: ``--set`` strings
    ("planner.type=lattice") or a {dotted.path: value} mapping."""
    p = paths.resolve_scene_name(str(path))
    if not p.exists() and p.suffix not in (".yaml", ".yml"):
        raise _unknown_scene(str(path))
    raw = _load_yaml_file(p)
    return build_scene(raw, source=str(p), base_dir=p.resolve().parent, overrides=overrides)


def scene_from_dict(
    data: Mapping[str, Any], overrides: Sequence[str] | Mapping[str, Any] = (), base_dir: Path | None = None
) -> Scene:
    """A scene built in code (same validation as a file)."""
    return build_scene(
        copy.deepcopy(dict(data)), source="<code>", base_dir=base_dir or paths.SCENES_DIR, overrides=overrides
    )


def _plain(value: Any) -> Any:
    """The same data with numpy scalars and arrays turned into Python numbers and lists (scenes built in
    code often carry them; the log stores the scene as YAML)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def parse_override(text: str) -> tuple[str, Any]:
    """ "a.b.c=value" -> ("a.b.c", value parsed as YAML)."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise BadInput("--set", text, "expected key.path=value")
    try:
        parsed = yaml.safe_load(value) if value.strip() else ""
    except yaml.YAMLError:
        raise BadInput("--set", key, f"value {value!r} is not valid YAML") from None
    return key, parsed


def _apply_override(doc: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    node: Any = doc
    for i, part in enumerate(parts[:-1]):
        nxt = node.get(part) if isinstance(node, dict) else None
        if nxt is None:
            nxt = {}
            node[part] = nxt
        elif not isinstance(nxt, dict):
            raise BadInput("--set", ".".join(parts[: i + 1]), f"holds the value {nxt!r}, not a section")
        node = nxt
    node[parts[-1]] = value


def _merge(base: dict[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in top.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            if "type" in v and out[k].get("type") not in (None, v["type"]):
                out[k] = copy.deepcopy(dict(v))  # another component type: replace whole
            else:
                out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def build_scene(
    raw: Any,
    *,
    source: str,
    base_dir: Path,
    overrides: Sequence[str] | Mapping[str, Any] = (),
) -> Scene:
    if not isinstance(raw, dict):
        raise BadInput(source, None, "a scene must be a YAML mapping (name, world, start, goal, ...)")
    for k in raw:
        if not isinstance(k, str):
            raise BadInput(source, str(k), "keys must be strings")
    doc = _plain(copy.deepcopy(raw))
    items = (
        list(overrides.items()) if isinstance(overrides, Mapping) else [parse_override(o) for o in overrides]
    )
    # a component's type first (it resets that component's parameters), then everything else in order
    items.sort(key=lambda kv: 0 if kv[0] == "stack" or kv[0].endswith(".type") else 1)
    set_keys = []
    recovery: list[tuple[Any, str]] = []  # --set recovery...: edits over the scene's list, in order
    for key, value in items:
        kind, _, rest = key.partition(".")
        if kind == "recovery":
            edit: Any = _plain(value)
            for part in reversed(rest.split(".") if rest else []):
                edit = {part: edit}
            recovery.append((edit, "recovery"))
            set_keys.append(key)
            continue
        if (
            kind in KINDS
            and rest == "type"
            and isinstance(doc.get(kind), dict)
            and doc[kind].get("type") != value
        ):
            doc[kind] = {}  # another component type: the old type's parameters mean nothing to it
        _apply_override(doc, key, _plain(value))
        set_keys.append(key)
    try:
        return _validate(doc, source, base_dir, recovery)
    except BadInput as exc:
        field_ = exc.field or ""
        hit = next(
            (
                k
                for k in set_keys
                if field_ == k
                or field_.startswith(k + ".")
                or k.startswith(field_ + ".")
                or field_.startswith(k + "[")
            ),
            None,
        )
        if hit is None and field_ == "recovery":  # a rule across the list and the components
            hit = next((k for k in set_keys if k in ("stack", "recovery") or k.endswith(".type")), None)
        if hit is not None:
            raise BadInput("--set", exc.field, exc.message) from None
        raise exc.located(source) from None


def _validate(
    doc: dict[str, Any], source: str, base_dir: Path, recovery: Sequence[tuple[Any, str]] = ()
) -> Scene:
    stack = doc.get("stack", "baseline")
    if not isinstance(stack, str) or stack not in STACKS:
        raise BadInput(source, "stack", f"unknown stack {stack!r}; available: {', '.join(STACKS)}")
    for kind in KINDS:
        if kind in doc and not isinstance(doc[kind], dict):
            raise BadInput(source, kind, "must be a mapping like {type: NAME, ...}")
    refuse_legacy(doc)
    preset = {k: v for k, v in STACKS[stack].items() if k != "recovery"}
    own = {k: v for k, v in doc.items() if k != "recovery"}
    layered = _merge(_with_localizer_preset({"localizer": DEFAULT_LOCALIZER, **preset}, own, source), own)
    layered["stack"] = stack
    entries = resolve([(STACKS[stack]["recovery"], "stack"), (doc.get("recovery"), "recovery"), *recovery])
    layered["recovery"] = [e.as_yaml() for e in entries]
    body = parse_params(SceneBody, {k: v for k, v in layered.items() if k != "recovery"})
    body = replace(body, recovery=entries)
    scene = Scene(body=body, data=layered, source=source, base_dir=base_dir)
    _check_geometry(scene)
    # build every component once: a typo in a name or a parameter is caught before anything runs
    built = {kind: _build_checked(scene, kind) for kind in KINDS}
    check_requirements(entries, built, {k: str(scene.component(k).get("type", "?")) for k in KINDS})
    _check_robot_sections(scene)
    from .safety import parse_safety

    try:
        parse_safety(scene.body.safety)
    except BadInput as exc:
        raise exc.located(source) from None
    return scene


def _build_checked(scene: Scene, kind: str) -> Any:
    """The scene's component; a parameter a recovery sets that the component does not take is that
    recovery's error (it needs another component)."""
    try:
        return scene.build(kind)
    except BadInput as exc:
        for e in scene.body.recovery:
            if any(exc.field == f"{kind}.{key}" for key in settings((e,), kind)):
                what = " or ".join(r.what for r in e.recovery.requires if r.kind == kind)
                name = scene.component(kind).get("type")
                raise BadInput(
                    None, "recovery", f"recovery {e.name!r} needs {what}; {kind} {name!r} does not"
                ) from None
        raise


def _with_localizer_preset(base: dict[str, Any], doc: dict[str, Any], source: str) -> dict[str, Any]:
    """``base`` with the sections of the preset named by the scene's ``localizer.preset`` merged over it;
    the key is removed from ``doc`` (the resolved scene holds the preset's values, not its name)."""
    loc = doc.get("localizer")
    if not isinstance(loc, dict) or "preset" not in loc:
        return base
    name = loc.pop("preset")
    if not isinstance(name, str) or name not in LOCALIZER_PRESETS:
        raise BadInput(
            source, "localizer.preset", f"unknown preset {name!r}; available: {', '.join(LOCALIZER_PRESETS)}"
        )
    preset = LOCALIZER_PRESETS[name]
    kind = preset["localizer"]["type"]
    if loc.get("type", kind) != kind:
        raise BadInput(
            source, "localizer.preset", f"{name!r} is a {kind} preset; localizer.type is {loc['type']!r}"
        )
    return _merge(base, preset)


def _check_robot_sections(scene: Scene) -> None:
    from .robot_params import DriveParams, LidarParams

    parse_params(DriveParams, scene.body.robot.drive, prefix="robot.drive")
    parse_params(LidarParams, scene.body.robot.lidar, prefix="robot.lidar")
    urdf = resolve_path(scene.body.robot.urdf, scene.base_dir)
    if not urdf.exists():
        raise BadInput(scene.source, "robot.urdf", f"{urdf} does not exist")


def resolve_path(p: str, base_dir: Path) -> Path:
    """A path from a scene: absolute; "shared:..." in the shared folder; else relative to the repository
    when it exists there, otherwise to the scene file's folder."""
    path = Path(p)
    if path.is_absolute():
        return path
    for base in (paths.DATA_DIR, base_dir):
        if (base / path).exists():
            return base / path
    return base_dir / path


def _resolve_map_path(spec: str | None, base_dir: Path, source: str) -> Path | None:
    if spec is None:
        return None
    if spec.startswith("shared:"):
        shared = paths.shared_dir()
        if shared is None:
            raise BadInput(
                source,
                "world.map",
                "needs the shared maps folder (../shared or $GRIDNAV_SHARED), which is absent",
            )
        return shared / spec[len("shared:") :]
    return resolve_path(spec, base_dir)


#: the largest robot map a scene may ask for (cells); 40 million float32 cells are 160 MB per map copy
MAX_CELLS = 40_000_000


def _check_geometry(scene: Scene) -> None:
    src = scene.source
    mp = scene.map_path()
    if mp is not None and not mp.is_file():
        raise BadInput(src, "world.map", f"map file {mp} does not exist")
    try:
        x0, y0, x1, y1 = scene.bounds()
    except BadInput as exc:
        raise exc.located(src, prefix=None) from None
    res = scene.body.prior.resolution
    cells = ((x1 - x0) / res) * ((y1 - y0) / res)  # float: before anything is allocated, and never overflows
    if not cells <= MAX_CELLS:
        raise BadInput(
            src, "prior.resolution", f"gives {cells:.3g} cells over the scene; the limit is {MAX_CELLS:.0e}"
        )
    try:
        truth = scene.truth_map()
    except BadInput as exc:
        raise exc.located(src, prefix=None) from None
    for name, pose in (("start", scene.start), ("goal", scene.goal)):
        if not (x0 <= pose.x < x1 and y0 <= pose.y < y1):
            raise BadInput(
                src, name, f"({pose.x:g}, {pose.y:g}) is outside the map [{x0:g}, {x1:g}] x [{y0:g}, {y1:g}]"
            )
        clearance = float(truth.clearance_at(np.array([pose.x, pose.y]), threshold=0.65))
        if clearance < RobotGeometry().inradius:
            raise BadInput(
                src,
                name,
                f"({pose.x:g}, {pose.y:g}) is inside or touching an obstacle (clearance {clearance:.2f} m)",
            )
