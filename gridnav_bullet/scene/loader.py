"""The resolved :class:`Scene` and its loading from YAML files or dicts, with presets and ``--set`` overrides.

A scene says what the world is, what the robot is given and which components drive it; a file or a dict
built in code becomes one validated :class:`Scene`, with the per-role random streams (:func:`component_rng`).

Resolution order (later wins): package defaults < the named ``stack`` preset < the scene file < ``--set``
overrides. A component entry whose ``type`` differs from the layer below replaces it whole (the parameters of
one planner mean nothing to another); with the same type the parameters merge.

Every mistake is a :class:`~gridnav_bullet.errors.BadInput` naming the file and the dotted field. YAML is
always loaded with ``yaml.safe_load``.
"""

from __future__ import annotations

import copy
import difflib
import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .. import paths
from ..errors import BadInput
from ..geometry import Pose2
from ..grid import OccupancyGrid, image_instead_of_map, load_ros_map, rasterize_rects, resample
from ..interfaces import ComponentContext, RobotGeometry
from ..limits import MAX_CELLS, check_particle_beams
from ..localization.particle_filter import ParticleFilter
from ..params import parse_params
from ..registry import KINDS, create
from ..robot_params import DriveParams, LidarParams
from ..solids import Solid, rasterize_solids, solids_bounds
from ..stack.recovery_list import check_requirements, refuse_legacy, resolve, settings
from ..stack.safety import parse_safety
from .presets import DEFAULT_LOCALIZER, LOCALIZER_PRESETS, STACKS
from .prior import add_noise
from .schema import Rect, SceneBody
from .sdf import SdfWorld, load_sdf

#: m: the margin around the solids, the start and the goal of a scene whose extent comes from its sdf world
SDF_MARGIN = 1.0


@dataclass(frozen=True, eq=False)
class Scene:
    """A resolved, validated scene. ``data`` is the resolved dict (what the log stores as scene.yaml);
    ``source`` the file it came from ("<code>" for scenes built in code); ``base_dir``: the folder relative
    paths are looked up in first (:func:`resolve_path`; the scene file's folder)."""

    body: SceneBody
    data: dict[str, Any]
    source: str = "<code>"
    base_dir: Path = paths.SCENES_DIR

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

    def sdf_path(self) -> Path | None:
        return _resolve_shared(self.body.world.sdf, self.base_dir, self.source, "world.sdf", relative=True)

    @functools.cached_property
    def sdf_world(self) -> SdfWorld | None:
        """The static models of the scene's Gazebo world (None without world.sdf)."""
        p = self.sdf_path()
        if p is None:
            return None
        return load_sdf(p, skip_unsupported=self.body.world.sdf_skip_unsupported)

    def world_solids(self, *, known_only: bool = False) -> tuple[Solid, ...]:
        """The sdf world's solids (none without world.sdf; none with known_only when world.sdf_known is
        false)."""
        sdf = self.sdf_world
        if sdf is None or (known_only and not self.body.world.sdf_known):
            return ()
        return sdf.solids

    def bounds(self) -> Rect:
        """The scene's extent: world.bounds, else the map's, else the sdf world's solids with the start
        and the goal, grown by SDF_MARGIN on every side."""
        w = self.body.world
        if w.bounds is not None:
            return w.bounds
        g = self.truth_source_grid()
        if g is not None:
            x0, x1, y0, y1 = g.extent
            return (x0, y0, x1, y1)
        (sx, sy), (gx, gy) = self.body.start[:2], self.body.goal[:2]
        b = solids_bounds(self.world_solids()) or (sx, sy, sx, sy)
        m = SDF_MARGIN
        return (
            min(b[0], sx, gx) - m,
            min(b[1], sy, gy) - m,
            max(b[2], sx, gx) + m,
            max(b[3], sy, gy) + m,
        )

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
            grid = rasterize_rects(rects, res, self.bounds())
        else:
            grid = resample(src, res)
            if rects:
                x0, x1, y0, y1 = grid.extent
                grid = rasterize_rects(rects, res, (x0, y0, x1, y1), base=grid.prob)
        top = self.body.world.wall_height
        solids = [s for s in self.world_solids(known_only=known_only) if s.in_band(top)]
        if not solids:
            return grid
        return grid.with_prob(rasterize_solids(grid.prob, res, grid.origin, solids))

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
        f"no such scene file or name{hint}; names: {', '.join(names)}, office:<seed>, field:<seed>, barn:<N>, real:<map>:<k>",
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
    """A scene built in code (same validation as a file). Its relative paths are looked up in ``base_dir``
    (default: the working directory), then in the working directory."""
    return build_scene(
        copy.deepcopy(dict(data)), source="<code>", base_dir=base_dir or Path.cwd(), overrides=overrides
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
    _check_load(scene, built["localizer"])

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

    parse_params(DriveParams, scene.body.robot.drive, prefix="robot.drive")
    parse_params(LidarParams, scene.body.robot.lidar, prefix="robot.lidar")
    urdf = resolve_path(scene.body.robot.urdf, scene.base_dir)
    if not urdf.exists():
        raise BadInput(scene.source, "robot.urdf", f"{urdf} does not exist")


def _check_load(scene: Scene, localizer: Any) -> None:
    """A particle filter's work per scan within its limit (gridnav_bullet/limits.py), for the densest
    scans the scene's lidar makes."""
    if isinstance(localizer, ParticleFilter):
        lidar = parse_params(LidarParams, scene.body.robot.lidar, prefix="robot.lidar")
        p = localizer.params
        check_particle_beams(p.particles, p.max_beams, lidar.beams_max)


def resolve_path(p: str, base_dir: Path) -> Path:
    """A path from a scene: absolute as given; relative: in the scene file's folder ``base_dir`` when it
    exists there, else in the working directory; ``urdf/NAME`` found in neither is the package's own robot
    model of that name (the default ``urdf/diffbot.urdf``). Found nowhere: the path in the scene's folder
    (which the error then names)."""
    path = Path(p)
    if path.is_absolute():
        return path
    for base in (base_dir, Path.cwd()):
        if (base / path).exists():
            return base / path
    if len(path.parts) > 1 and path.parts[0] == paths.URDF_DIR.name:
        shipped = paths.URDF_DIR.joinpath(*path.parts[1:])
        if shipped.is_file():
            return shipped
    return base_dir / path


def _resolve_map_path(spec: str | None, base_dir: Path, source: str) -> Path | None:
    return _resolve_shared(spec, base_dir, source, "world.map")


def _resolve_shared(
    spec: str | None, base_dir: Path, source: str, field: str, *, relative: bool = False
) -> Path | None:
    """A file a scene names: "shared:..." in the shared folder, else :func:`resolve_path` (``relative``:
    relative to the scene file's folder only)."""
    if spec is None:
        return None
    if spec.startswith("shared:"):
        shared = paths.shared_dir()
        if shared is None:
            raise BadInput(
                source,
                field,
                "needs the shared maps folder (../shared or $GRIDNAV_SHARED), which is absent",
            )
        return shared / spec[len("shared:") :]
    if relative:
        return Path(spec) if Path(spec).is_absolute() else base_dir / spec
    return resolve_path(spec, base_dir)


def _check_geometry(scene: Scene) -> None:
    src = scene.source
    mp = scene.map_path()
    if mp is not None and not mp.is_file():
        raise BadInput(src, "world.map", f"map file {mp} does not exist")
    sp = scene.sdf_path()
    if sp is not None and not sp.is_file():
        raise BadInput(src, "world.sdf", f"world file {sp} does not exist")
    image = image_instead_of_map(mp) if mp is not None else None
    if image is not None:
        raise BadInput(src, "world.map", image)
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
