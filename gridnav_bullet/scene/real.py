"""Real maps as scenes: ``real:<map>:<k>`` is start/goal pair k on the ROS map in the shared folder's
``maps/<map>/`` (``../shared`` or ``$GRIDNAV_SHARED``, :func:`gridnav_bullet.paths.shared_dir`).

The map is the world (``world.map``: its occupied cells become pybullet walls, as in scenes/house.yaml) and the
robot's prior is the same map at 0.05 m with the shipped real-map scenes' noise. :func:`real_pairs` lists a
map's pairs, :func:`real_scene` builds the scene dict for :func:`gridnav_bullet.scene.scene_from_dict`.

The pairs are a pure function of the map file (its YAML and image) and the constants below; the same
file gives the same pairs, always. The rule, on the map resampled to :data:`RESOLUTION` (0.05 m; a coarse cell
takes the largest probability of the cells it covers):

1. Obstacles are the cells with p >= 0.1 (the planners' threshold, so unknown space is an obstacle); each free
   cell's clearance is the distance from its centre to the nearest obstacle cell's centre (the planners'
   lookup, :meth:`~gridnav_bullet.grid.OccupancyGrid.distance_field`).
2. The route region is the cells with clearance >= :data:`ROUTE_CLEARANCE` = the clearance rule's twist
   requirement with margin 0 on this grid (gridnav_bullet/clearance.py: circumradius 0.354 m of the 0.5 m
   body + one cell = 0.404 m): along a route in it the body can twist in place anywhere, so the paper stack's
   lattice planner can follow it whatever the turns. Only its largest 8-connected component is kept.
3. Endpoints are the route region's cells with clearance >= :data:`ENDPOINT_CLEARANCE` (0.1 m more: an
   estimate 0.1 m off still stands outside every margin).
4. Pairs are drawn with ``np.random.default_rng(PAIR_SEED)`` (one seed for every map and every k): a start
   uniformly among the endpoints at least :data:`SPREAD` m from every endpoint of the pairs already accepted;
   the geodesic distance from it (Dijkstra on the route region, 16-connected moves: at most 2.7 % longer
   than the shortest path); then a goal uniformly among the endpoints, also :data:`SPREAD` m from earlier
   endpoints, with the straight-line and the geodesic distance both within [MIN_DISTANCE, MAX_DISTANCE] =
   [10, 40] m and "not in the same room": geodesic / straight >= :data:`DETOUR` (1.3) or a wall of the map
   (a cell with p > the map's occupied_thresh: walls and furniture, which an occupancy map cannot tell
   apart) on the straight segment. A start with no such goal is dropped. Up to :data:`MAX_PAIRS` pairs are
   accepted, in order, from :data:`MAX_DRAWS` starts; pair k is the k-th accepted.
5. The start's heading points at the geodesic path's first point :data:`HEADING_LOOKAHEAD` (1 m) along it.
6. Time limit: :data:`TIME_BASE` + :data:`TIME_FACTOR` x geodesic / :data:`SLOW_SPEED`, rounded up to 10 s:
   0.25 m/s is the paper stack's tunnel speed at precision 0.25 (s_max 0.5 m/s x P / full_speed_precision
   0.5), the slowest it drives; x3 covers the lattice path's detours beyond the grid geodesic, twists in
   place and safety stops; 30 s the start (the filter's first corrections, the first plan). 20 m of
   geodesic give 270 s, like the shipped house, warehouse and maze scenes (240-300 s for 12-18 m).
   Goal tolerance 0.3 m, the other scenes'.

A map too small for such a pair yields fewer (tb3_world, a 5 m arena: none); docs/scenes.md lists each map's
count. Units: metres, radians, seconds; positions are map-frame coordinates rounded to the millimetre.
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

from .. import paths
from ..clearance import ClearanceRule
from ..errors import BadInput
from ..grid import PAPER_THRESHOLD, OccupancyGrid, load_ros_map, resample
from ..interfaces import GOAL_TOLERANCE, RobotGeometry
from ..planning.fields import grid_graph

#: the prefix of a real-map scene reference: "real:freiburg_aces:0" is pair 0 on maps/freiburg_aces
REAL_PREFIX = "real:"
#: the stack a real-map scene runs unless overridden: the paper's, as in the shipped real-map scenes
REAL_STACK = "paper"
#: m per cell of the rule's grid and of the robot's prior
RESOLUTION = 0.05
#: m: the route region's clearance (the twist requirement of the clearance rule, margin 0, on RESOLUTION)
ROUTE_CLEARANCE = ClearanceRule.of(RobotGeometry(), 0.0).on_grid(RESOLUTION).twist()
#: m: the start's and the goal's clearance
ENDPOINT_CLEARANCE = ROUTE_CLEARANCE + 0.1
#: m: the straight-line and the geodesic start-goal distances are within [MIN_DISTANCE, MAX_DISTANCE]
MIN_DISTANCE, MAX_DISTANCE = 10.0, 40.0
#: geodesic / straight-line distance from which start and goal count as in different rooms
DETOUR = 1.3
#: m: a pair's endpoints keep this far from the endpoints of the pairs accepted before it
SPREAD = 2.0
#: the most pairs a map gives, and the starts drawn to find them
MAX_PAIRS, MAX_DRAWS = 8, 100
#: the seed of the pair draw: the same for every map and every k
PAIR_SEED = 0x4EA1
#: m along the geodesic path of the point the start's heading points at
HEADING_LOOKAHEAD = 1.0
#: the time limit: TIME_BASE + TIME_FACTOR x geodesic / SLOW_SPEED (s, m/s), rounded up to 10 s
TIME_BASE, TIME_FACTOR, SLOW_SPEED = 30.0, 3.0, 0.25
#: the prior's synthetic SLAM error, as in the shipped real-map scenes (scenes/house.yaml)
PRIOR_NOISE: dict[str, float] = {"prob_sigma": 0.02}

#: 16-connected moves (drow, dcol): the 8 neighbours and the 8 knight moves
_MOVES16 = np.array(
    [(dr, dc) for dr in range(-2, 3) for dc in range(-2, 3) if (dr, dc) != (0, 0) and math.gcd(dr, dc) == 1]
)


@dataclass(frozen=True)
class RealPair:
    """Pair ``index`` on map ``map_name``. start: (x, y, theta); goal: (x, y) (m, rad, map frame).
    straight, geodesic: the start-goal distances (m). wall_between: a map wall lies on the straight
    segment. start_clearance, goal_clearance: their clearance on the rule's grid (m). time_limit (s)."""

    map_name: str
    index: int
    start: tuple[float, float, float]
    goal: tuple[float, float]
    straight: float
    geodesic: float
    wall_between: bool
    start_clearance: float
    goal_clearance: float
    time_limit: float

    @property
    def detour(self) -> float:
        """geodesic / straight-line distance."""
        return self.geodesic / self.straight


# ----------------------------------------------------------------------------------------------------------
# References and maps
# ----------------------------------------------------------------------------------------------------------


def parse_real_ref(ref: str) -> tuple[str, int] | None:
    """``"real:freiburg_aces:3"`` -> ("freiburg_aces", 3); None when ``ref`` is not a real-map reference.
    BadInput for a malformed one."""
    if not ref.startswith(REAL_PREFIX):
        return None
    name, sep, k = ref[len(REAL_PREFIX) :].rpartition(":")
    if not sep or not name or not k.isdigit():
        raise BadInput(
            ref, None, "a real-map scene is real:<map>:<k> with a map folder name and an integer k"
        )
    return name, int(k)


def real_label(name: str, k: int) -> str:
    """The scene's name and id part: ("freiburg_aces", 0) -> "real_freiburg_aces_0"."""
    return f"real_{name}_{k}"


def maps_dir() -> Path | None:
    """The shared folder's maps/, None when the shared folder is absent."""
    shared = paths.shared_dir()
    return shared / "maps" if shared is not None else None


def map_names() -> list[str]:
    """The names of the maps in the shared folder: its maps/ subfolders holding exactly one YAML."""
    root = maps_dir()
    if root is None:
        return []
    return sorted(d.name for d in root.iterdir() if d.is_dir() and len(list(d.glob("*.yaml"))) == 1)


def map_yaml(name: str) -> Path:
    """The map_server YAML of map ``name``; BadInput naming the maps there are when there is no such map."""
    root = maps_dir()
    if root is None:
        raise BadInput(
            f"{REAL_PREFIX}{name}",
            None,
            "needs the shared maps folder (../shared or $GRIDNAV_SHARED), which is absent",
        )
    names = map_names()
    if name not in names:
        raise BadInput(
            f"{REAL_PREFIX}{name}",
            None,
            f"no map {name!r} in the shared maps folder; maps: {', '.join(names) or 'none'}",
        )
    return next((root / name).glob("*.yaml"))


# ----------------------------------------------------------------------------------------------------------
# The pairs
# ----------------------------------------------------------------------------------------------------------


def real_pairs(name: str) -> tuple[RealPair, ...]:
    """Map ``name``'s pairs by the rule of the module's docstring (cached per map file content)."""
    path = map_yaml(name)
    return _pairs_cached(name, str(path), _file_digest(path))


def real_pair(name: str, k: int) -> RealPair:
    """Pair ``k`` of map ``name``; BadInput saying how many the map has when there is no pair k."""
    pairs = real_pairs(name)
    if k < len(pairs):
        return pairs[k]
    ref = f"{REAL_PREFIX}{name}:{k}"
    if not pairs:
        others = [n for n in map_names() if n != name]
        raise BadInput(
            ref,
            None,
            f"map {name!r} holds no start/goal pair {MIN_DISTANCE:g}-{MAX_DISTANCE:g} m apart at "
            f"{ROUTE_CLEARANCE:.3f} m clearance (docs/scenes.md); other maps: {', '.join(others) or 'none'}",
        )
    raise BadInput(ref, None, f"map {name!r} has {len(pairs)} pairs: k = 0-{len(pairs) - 1}")


def real_scene(name: str, k: int) -> dict[str, Any]:
    """The scene dict of pair ``k`` on map ``name`` (see the module's docstring)."""
    pair = real_pair(name, k)
    path = map_yaml(name)
    n = len(real_pairs(name))
    wall = ", a wall between them" if pair.wall_between else ""
    return {
        "name": real_label(name, k),
        "description": (
            f"real map {name}, pair {k} of {n}: start and goal {pair.straight:.1f} m apart, "
            f"{pair.geodesic:.1f} m along the free space (x{pair.detour:.2f}{wall})"
        ),
        "seed": 0,
        "stack": REAL_STACK,
        "world": {"map": f"shared:maps/{name}/{path.name}"},
        "start": list(pair.start),
        "goal": list(pair.goal),
        "goal_tolerance": GOAL_TOLERANCE,
        "time_limit": pair.time_limit,
        "prior": {"resolution": RESOLUTION, "noise": dict(PRIOR_NOISE)},
    }


def rule_grid(path: Path) -> OccupancyGrid:
    """The map at the rule's resolution (what the robot's prior is before its noise)."""
    return resample(load_ros_map(path), RESOLUTION)


def _file_digest(path: Path) -> str:
    """sha256 of the map's YAML and image: the cache key (the pairs depend on nothing else)."""
    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    h = hashlib.sha256(path.read_bytes())
    image = path.parent / str(doc.get("image", "")) if isinstance(doc, dict) else None
    if image is not None and image.is_file():
        h.update(image.read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=16)
def _pairs_cached(name: str, path: str, digest: str) -> tuple[RealPair, ...]:
    del digest  # the cache key only
    return tuple(find_pairs(name, Path(path)))


def find_pairs(name: str, path: Path) -> list[RealPair]:
    """The rule of the module's docstring on the map at ``path`` (uncached)."""
    grid = rule_grid(path)
    wall_threshold = float(yaml.safe_load(path.read_text(encoding="utf-8"))["occupied_thresh"])
    walls = grid.prob > wall_threshold
    clear = grid.distance_field(PAPER_THRESHOLD)
    region = _largest_component(clear >= ROUTE_CLEARANCE)
    ends = np.flatnonzero(region & (clear >= ENDPOINT_CLEARANCE))
    if ends.size < 2:
        return []
    xy = grid.cell_to_world(np.stack(np.unravel_index(ends, grid.shape), axis=-1))
    if np.hypot(*(xy.max(axis=0) - xy.min(axis=0))) < MIN_DISTANCE:
        return []
    graph = grid_graph(region, _MOVES16, grid.resolution)
    rng = np.random.default_rng(PAIR_SEED)
    taken = np.empty((0, 2))
    pairs: list[RealPair] = []
    for _ in range(MAX_DRAWS):
        if len(pairs) == MAX_PAIRS:
            break
        open_ = _far_from(xy, taken)
        if not open_.any():
            break
        i = int(rng.choice(np.flatnonzero(open_)))
        geo_all, pred = dijkstra(
            graph, indices=int(ends[i]), limit=MAX_DISTANCE + 1e-6, return_predecessors=True
        )
        geo = geo_all[ends]
        straight = np.hypot(*(xy - xy[i]).T)
        ok = open_ & _within(geo) & _within(straight)
        j = _pick_goal(rng, np.flatnonzero(ok), geo, straight, xy, i, walls, grid)
        if j is None:
            continue
        pairs.append(_pair(name, len(pairs), grid, xy, clear, ends, pred, i, j, geo[j], straight[j], walls))
        taken = np.vstack([taken, xy[[i, j]]])
    return pairs


def _largest_component(mask: np.ndarray) -> np.ndarray:
    labels, n = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    if n == 0:
        return mask
    sizes = np.bincount(labels.ravel())[1:]
    return labels == 1 + int(np.argmax(sizes))


def _far_from(xy: np.ndarray, taken: np.ndarray) -> np.ndarray:
    """(N,) bool: the points xy (N, 2) at least SPREAD from every point of taken (M, 2)."""
    if taken.size == 0:
        return np.ones(len(xy), dtype=bool)
    d = np.min(np.hypot(xy[:, None, 0] - taken[None, :, 0], xy[:, None, 1] - taken[None, :, 1]), axis=1)
    return d >= SPREAD


def _within(d: np.ndarray) -> np.ndarray:
    return (d >= MIN_DISTANCE) & (d <= MAX_DISTANCE)


def _pick_goal(
    rng: np.random.Generator,
    cands: np.ndarray,
    geo: np.ndarray,
    straight: np.ndarray,
    xy: np.ndarray,
    i: int,
    walls: np.ndarray,
    grid: OccupancyGrid,
) -> int | None:
    """The first of the candidates, in a random order, that is not in the start's room (see the rule)."""
    order = cands[rng.permutation(cands.size)]
    for chunk in np.array_split(order, max(1, math.ceil(order.size / 256))):
        if chunk.size == 0:
            continue
        apart = (geo[chunk] / straight[chunk] >= DETOUR) | _wall_between(xy[i], xy[chunk], walls, grid)
        hit = np.flatnonzero(apart)
        if hit.size:
            return int(chunk[hit[0]])
    return None


def _wall_between(a: np.ndarray, b: np.ndarray, walls: np.ndarray, grid: OccupancyGrid) -> np.ndarray:
    """(N,) bool: a wall cell lies on the segment from a (2,) to each of b (N, 2), sampled every half cell."""
    n = int(math.ceil(MAX_DISTANCE / (0.5 * grid.resolution))) + 1
    f = np.linspace(0.0, 1.0, n)
    pts = a[None, None, :] + f[None, :, None] * (b[:, None, :] - a[None, None, :])  # (N, n, 2)
    rc = grid.world_to_cell(pts.reshape(-1, 2))
    inside = grid.in_bounds(rc)
    hit = np.zeros(len(rc), dtype=bool)
    hit[inside] = walls[rc[inside, 0], rc[inside, 1]]
    return hit.reshape(len(b), n).any(axis=1)


def _pair(
    name: str,
    index: int,
    grid: OccupancyGrid,
    xy: np.ndarray,
    clear: np.ndarray,
    ends: np.ndarray,
    pred: np.ndarray,
    i: int,
    j: int,
    geodesic: float,
    straight: float,
    walls: np.ndarray,
) -> RealPair:
    route = _path_cells(pred, int(ends[j]))  # start ... goal, flat cell indices
    pts = grid.cell_to_world(np.stack(np.unravel_index(route, grid.shape), axis=-1))
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    ahead = pts[min(int(np.searchsorted(along, HEADING_LOOKAHEAD)), len(pts) - 1)]
    sx, sy = xy[i]
    gx, gy = xy[j]
    theta = math.atan2(ahead[1] - sy, ahead[0] - sx)
    limit = 10.0 * math.ceil((TIME_BASE + TIME_FACTOR * _r(geodesic) / SLOW_SPEED) / 10.0)
    return RealPair(
        map_name=name,
        index=index,
        start=(_r(sx), _r(sy), _r(theta)),
        goal=(_r(gx), _r(gy)),
        straight=_r(straight),
        geodesic=_r(geodesic),
        wall_between=bool(_wall_between(xy[i], xy[[j]], walls, grid)[0]),
        start_clearance=_r(clear.flat[ends[i]]),
        goal_clearance=_r(clear.flat[ends[j]]),
        time_limit=limit,
    )


def _path_cells(pred: np.ndarray, goal: int) -> np.ndarray:
    """The cells of the Dijkstra tree's path to ``goal``, from the source to the goal."""
    out = [goal]
    while pred[out[-1]] >= 0:
        out.append(int(pred[out[-1]]))
    return np.array(out[::-1], dtype=np.int64)


def _r(v: float) -> float:
    """Rounded to the millimetre (keeps the scene readable)."""
    return round(float(v), 3)
