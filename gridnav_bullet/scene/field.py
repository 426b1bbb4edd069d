"""Seeded cluttered fields: small posts filling a walled corridor, the start inside it, the goal in an open
hall beyond.

:func:`field` returns a scene dict for :func:`gridnav_bullet.scene.scene_from_dict`; :func:`field_layout`
returns the same plan as a :class:`FieldLayout` for tests and plots. Everything is drawn from
``np.random.default_rng([seed, FIELD_STREAM])``: the same seed gives the same field, always. Sweeps and the
test matrix refer to them as ``field:<seed>``.

The plan, along x: a walled corridor ``corridor_width`` wide (inside the walls): a free strip
``start_depth`` deep where the robot starts, then the field, ``field_depth`` deep, then ``exit_depth`` of
free corridor, then a square hall ``hall_size`` on a side whose west wall has the corridor's mouth in its
middle. The goal lies near the hall's centre, more than the lidar's 8 m range from every wall. The field
is rows of posts across the corridor, ``row_spacing`` apart (centre to centre), each post a box with edges
drawn from ``post_size`` and shifted along x by up to ``row_jitter``; along a row the gaps between
neighbouring posts (and between the outer posts and the walls) are drawn from ``gap``, so each row's
narrowest gap is between 0.6 and 1.2 m by default and the rows are staggered at random.

Validity (an oracle independent of the planners, resampled until it holds): on the rasterized ground
truth (a cell touched by a wall or a post is occupied), the Euclidean distance transform of the free cells
gives each cell its clearance (centre to the nearest occupied cell's centre, less one cell for the
rasterization); the cells with clearance >= ``clearance`` (default 0.30 m: the 0.5 m robot's inradius plus
5 cm on each side, the body driving straight through a 0.6 m gap) must hold the start and the goal in one
8-connected region: a grid flood fill of the robot's body disc. :attr:`FieldLayout.bottleneck` is the
largest clearance at which that still holds (the widest route's narrowest half-gap).

Units: metres and radians; the world frame has its origin at the lower-left outer corner.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

from ..errors import BadInput
from ..grid import rasterize_rects
from ..params import parse_params, require

Rect = tuple[float, float, float, float]  # (x_min, y_min, x_max, y_max), m

#: the prefix of a generated field reference: "field:7" is field(7)
FIELD_PREFIX = "field:"
#: the second word of the field generator's RNG seed (the first is the field's seed)
FIELD_STREAM = 0xF1E1D


#: the stack a generated field runs unless an override says otherwise (as for offices, the paper's)
FIELD_STACK = "paper"


@dataclass(frozen=True)
class FieldParams:
    """What :func:`field` draws from; ranges are (low, high), drawn uniformly (see the module doc). Lengths
    in m. wall: wall thickness. clearance: the oracle's route clearance; endpoint_clearance: the start's
    and the goal's. resolution: m per cell of the check. time_limit_base (s) + time_limit_per_metre (s/m)
    x the straight distance start -> goal: the scene's time limit. prior_noise: the scene's prior.noise.
    max_attempts: fields drawn before giving up."""

    corridor_width: tuple[float, float] = (3.0, 6.0)
    field_depth: tuple[float, float] = (4.0, 7.0)
    start_depth: float = 1.5
    exit_depth: float = 1.0
    row_spacing: tuple[float, float] = (1.2, 1.8)
    row_jitter: float = 0.15
    post_size: tuple[float, float] = (0.1, 0.3)
    gap: tuple[float, float] = (0.6, 1.2)
    hall_size: tuple[float, float] = (17.5, 20.0)
    goal_jitter: float = 0.5
    start_heading: float = 0.8  # rad: the start's heading is drawn within +-this of the corridor's axis
    wall: float = 0.15
    clearance: float = 0.30
    endpoint_clearance: float = 0.6
    resolution: float = 0.05
    time_limit_base: float = 60.0
    time_limit_per_metre: float = 5.0
    prior_noise: dict[str, Any] = field(default_factory=lambda: {"prob_sigma": 0.02, "holes": 0.01})
    max_attempts: int = 50

    def __post_init__(self) -> None:
        for name in ("corridor_width", "field_depth", "row_spacing", "post_size", "gap", "hall_size"):
            lo, hi = getattr(self, name)
            require(0 < lo <= hi, name, f"needs 0 < low <= high, got {[lo, hi]}")
        for name in ("start_depth", "exit_depth", "wall", "clearance", "endpoint_clearance", "resolution"):
            require(getattr(self, name) > 0, name, "must be positive (m)")
        for name in ("row_jitter", "goal_jitter", "start_heading", "time_limit_base", "time_limit_per_metre"):
            require(getattr(self, name) >= 0, name, "must be >= 0")
        require(
            self.corridor_width[0] >= 2 * self.gap[1] + self.post_size[1],
            "corridor_width",
            "must hold at least one post between two of the widest gaps",
        )
        require(
            self.hall_size[0] >= self.corridor_width[1] + 2 * self.wall,
            "hall_size",
            "narrower than the corridor",
        )
        require(self.max_attempts >= 1, "max_attempts", "must be >= 1")


@dataclass(frozen=True)
class FieldLayout:
    """One generated field. bounds: (0, 0, X, Y). corridor, hall: their free rectangles. walls: wall
    rectangles; posts: the field's boxes. start: (x, y, theta); goal: (x, y). row_gaps: per row, the gaps
    along it (m). bottleneck: the oracle's widest-route clearance (m, see the module doc)."""

    seed: int
    params: FieldParams
    bounds: Rect
    corridor: Rect
    hall: Rect
    walls: tuple[Rect, ...]
    posts: tuple[Rect, ...]
    row_gaps: tuple[tuple[float, ...], ...]
    start: tuple[float, float, float]
    goal: tuple[float, float]
    bottleneck: float
    attempts: int

    def scene_dict(self) -> dict[str, Any]:
        """The scene for scene_from_dict, with the paper's stack like the generated offices (an override
        chooses another)."""
        p = self.params
        width = self.corridor[3] - self.corridor[1]
        narrowest = min(min(g) for g in self.row_gaps)
        distance = math.hypot(self.goal[0] - self.start[0], self.goal[1] - self.start[1])
        return {
            "name": f"field{self.seed}",
            "stack": FIELD_STACK,
            "description": (
                f"generated field (seed {self.seed}): {len(self.posts)} posts in {len(self.row_gaps)} rows "
                f"across a {width:.2f} m corridor, narrowest gap {narrowest:.2f} m, widest route's "
                f"bottleneck {2 * self.bottleneck:.2f} m; goal in a {self.hall[2] - self.hall[0]:.1f} m hall"
            ),
            "seed": 0,
            "world": {
                "bounds": list(self.bounds),
                "walls": [list(w) for w in self.walls],
                "obstacles": [{"name": f"post{i}", "rect": list(r)} for i, r in enumerate(self.posts)],
            },
            "start": list(self.start),
            "goal": list(self.goal),
            "time_limit": round(p.time_limit_base + p.time_limit_per_metre * distance, 1),
            "prior": {"resolution": p.resolution, "noise": dict(p.prior_noise)},
        }


# ----------------------------------------------------------------------------------------------------------
# Public entry points
# ----------------------------------------------------------------------------------------------------------


def field_scene(seed: int, **params: Any) -> dict[str, Any]:
    """A generated field as a scene dict (see module doc). ``params``: any field of :class:`FieldParams`.
    Bad parameters raise BadInput naming the field."""
    return field_layout(seed, **params).scene_dict()


def field_layout(seed: int, **params: Any) -> FieldLayout:
    """The field of ``seed`` as a :class:`FieldLayout`; resampled until the oracle passes it."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise BadInput("field", "seed", f"must be an integer >= 0, got {seed!r}")
    p = _parse(params)
    rng = np.random.default_rng([int(seed), FIELD_STREAM])
    for attempt in range(1, p.max_attempts + 1):
        layout = _draw_field(int(seed), p, rng, attempt)
        if layout is not None:
            return layout
    raise BadInput("field", "max_attempts", f"no passable field for seed {seed} in {p.max_attempts} attempts")


def parse_field_ref(ref: str) -> int | None:
    """``"field:7"`` -> 7; None when ``ref`` is not a field reference. BadInput for "field:x"."""
    if not ref.startswith(FIELD_PREFIX):
        return None
    text = ref[len(FIELD_PREFIX) :]
    if not text.isdigit():
        raise BadInput(ref, None, "a generated field is field:<seed> with an integer seed >= 0")
    return int(text)


def clearance_map(rects: list[Rect], bounds: Rect, resolution: float) -> tuple[np.ndarray, Any]:
    """The oracle's (H, W) clearance (m) of every cell of the rasterized rectangles (0 on occupied cells)
    and the raster grid (for cell <-> world)."""
    grid = rasterize_rects(rects, resolution, bounds)
    free = grid.prob < 0.5
    clearance = (ndimage.distance_transform_edt(free) - 1.0) * resolution
    return np.where(free, np.maximum(clearance, 0.0), 0.0), grid


def connected_at(clearance: np.ndarray, level: float, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """True when cells a and b (row, col) lie in one 8-connected region of cells with clearance >= level."""
    labels, _ = ndimage.label(clearance >= level, structure=np.ones((3, 3), dtype=bool))
    return bool(labels[a] != 0 and labels[a] == labels[b])


def bottleneck(clearance: np.ndarray, a: tuple[int, int], b: tuple[int, int], resolution: float) -> float:
    """The largest clearance level (m) at which a and b stay connected: the widest route's narrowest
    clearance (bisection to a tenth of a cell)."""
    lo, hi = 0.0, float(min(clearance[a], clearance[b]))
    if not connected_at(clearance, lo + 1e-9, a, b):
        return 0.0
    while hi - lo > 0.1 * resolution:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if connected_at(clearance, mid, a, b) else (lo, mid)
    return lo


# ----------------------------------------------------------------------------------------------------------
# The steps of one draw
# ----------------------------------------------------------------------------------------------------------


def _parse(mapping: Mapping[str, Any]) -> FieldParams:
    try:
        return parse_params(FieldParams, mapping)
    except BadInput as exc:
        raise exc.located("field") from None


def _r(v: float) -> float:
    """Rounded to the millimetre (keeps the scene YAML readable)."""
    return round(float(v), 3)


def _frame(p: FieldParams, rng: np.random.Generator) -> tuple[Rect, Rect, Rect, list[Rect]]:
    """Bounds, the corridor's and the hall's free rectangles and the walls around them."""
    t = p.wall
    width = rng.uniform(*p.corridor_width)
    depth = rng.uniform(*p.field_depth)
    side = rng.uniform(*p.hall_size)
    y_total = side + 2 * t
    x_mouth = t + p.start_depth + depth + p.exit_depth  # the hall's west wall begins here
    x_total = x_mouth + t + side + t
    c0, c1 = y_total / 2 - width / 2, y_total / 2 + width / 2
    corridor = (t, c0, x_mouth + t, c1)
    hall = (x_mouth + t, t, x_total - t, y_total - t)
    walls = [
        (0.0, c0 - t, x_mouth, c0),  # the corridor's south wall
        (0.0, c1, x_mouth, c1 + t),  # north
        (0.0, c0, t, c1),  # its closed west end
        (x_mouth, 0.0, x_total, t),  # the hall's south wall
        (x_mouth, y_total - t, x_total, y_total),  # north
        (x_total - t, t, x_total, y_total - t),  # east
        (x_mouth, t, x_mouth + t, c0),  # west, below the mouth
        (x_mouth, c1, x_mouth + t, y_total - t),  # west, above the mouth
    ]
    rounded = [tuple(_r(v) for v in r) for r in (corridor, hall, (0.0, 0.0, x_total, y_total), *walls)]
    return rounded[2], rounded[0], rounded[1], rounded[3:]  # type: ignore[return-value]


def _row(
    p: FieldParams, rng: np.random.Generator, x: float, y0: float, y1: float
) -> tuple[list[Rect], tuple[float, ...]]:
    """One row of posts across the corridor [y0, y1] around x: each gap before a post drawn from p.gap;
    a post goes in only while at least the low end of p.gap is left to the far wall. Returns the posts and
    the gaps along the row (wall to post, post to post, post to wall)."""
    posts: list[Rect] = []
    y = y0 + rng.uniform(*p.gap)
    while True:
        w, h = rng.uniform(*p.post_size, size=2)
        if y + h + p.gap[0] > y1:
            break
        cx = x + rng.uniform(-p.row_jitter, p.row_jitter)
        posts.append((_r(cx - w / 2), _r(y), _r(cx + w / 2), _r(y + h)))
        y += h + rng.uniform(*p.gap)
    edges = [y0, *(v for r in posts for v in (r[1], r[3])), y1]
    return posts, tuple(_r(edges[k + 1] - edges[k]) for k in range(0, len(edges), 2))


def _draw_field(seed: int, p: FieldParams, rng: np.random.Generator, attempt: int) -> FieldLayout | None:
    bounds, corridor, hall, walls = _frame(p, rng)
    t = p.wall
    x_field0 = t + p.start_depth
    x_field1 = corridor[2] - t - p.exit_depth
    posts: list[Rect] = []
    row_gaps: list[tuple[float, ...]] = []
    x = x_field0 + p.post_size[1] / 2 + p.row_jitter
    while x <= x_field1 - p.post_size[1] / 2 - p.row_jitter:
        row, gaps = _row(p, rng, x, corridor[1], corridor[3])
        posts += row
        row_gaps.append(gaps)
        x += rng.uniform(*p.row_spacing)
    cy = (corridor[1] + corridor[3]) / 2
    half = (corridor[3] - corridor[1]) / 2 - p.endpoint_clearance - 0.05
    start = (
        _r(t + p.endpoint_clearance + 0.15),
        _r(cy + rng.uniform(-half, half)),
        _r(rng.uniform(-p.start_heading, p.start_heading)),
    )
    hx, hy = (hall[0] + hall[2]) / 2, (hall[1] + hall[3]) / 2
    goal = (
        _r(hx + rng.uniform(-p.goal_jitter, p.goal_jitter)),
        _r(hy + rng.uniform(-p.goal_jitter, p.goal_jitter)),
    )
    clearance, grid = clearance_map([*walls, *posts], bounds, p.resolution)
    a = tuple(int(v) for v in grid.world_to_cell(np.array(start[:2])))
    b = tuple(int(v) for v in grid.world_to_cell(np.array(goal)))
    if min(clearance[a], clearance[b]) < p.endpoint_clearance - p.resolution:
        return None
    if not connected_at(clearance, p.clearance, a, b):  # type: ignore[arg-type]
        return None
    return FieldLayout(
        seed=seed,
        params=p,
        bounds=bounds,
        corridor=corridor,
        hall=hall,
        walls=tuple(walls),
        posts=tuple(posts),
        row_gaps=tuple(row_gaps),
        start=start,  # type: ignore[arg-type]
        goal=goal,
        bottleneck=_r(bottleneck(clearance, a, b, p.resolution)),  # type: ignore[arg-type]
        attempts=attempt,
    )
