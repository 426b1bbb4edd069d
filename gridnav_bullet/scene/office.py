"""Seeded office floor plans: outer walls, one or two corridors, rooms off the corridors with doorways of
realistic widths, furniture inside the rooms, and a start and a goal in different rooms.

:func:`office` returns a scene dict for :func:`gridnav_bullet.scene.scene_from_dict`; :func:`office_layout`
returns the same plan as an :class:`OfficeLayout` (rooms, doors, furniture) for tests and plots. Everything
is drawn from ``np.random.default_rng(seed)``: the same seed gives the same office, always.

Validity (resampled until it holds): on the rasterized ground truth (every wall and every piece of
furniture, known or not), the cells whose distance field is at least ``clearance`` form a connected region
that holds both the start and the goal, and both have at least ``endpoint_clearance``. The default
clearance, 0.47 m, is what both stacks' planners need with the truth: the baseline grid_astar inflates by
the 0.5 m square robot's circumradius (0.354 m) plus a 0.1 m margin, and the rasterized walls cost up to a
cell more. Doors narrower than about 0.95 m still occur in a layout (widths are drawn from 0.8 to 1.5 m), but
then not on every route between the start and the goal. Use ``clearance=0.30`` (the inradius plus 5 cm:
the body can just drive through) for layouts only the lattice planner can cross. Sweeps and the test matrix
refer to generated scenes as ``office:<seed>``.

Units: metres and radians; the world frame has its origin at the lower-left outer corner.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np
from scipy import ndimage

from ..errors import BadInput
from ..grid import OccupancyGrid, rasterize_rects
from ..params import parse_params, require

Rect = tuple[float, float, float, float]  # (x_min, y_min, x_max, y_max), m

#: the prefix of a generated scene reference: "office:7" is office(7)
OFFICE_PREFIX = "office:"
#: the stack a generated office runs with unless overridden: the paper's, as in scenes 1-3
OFFICE_STACK = "paper"


@dataclass(frozen=True)
class OfficeParams:
    """What :func:`office` draws from. Ranges are (low, high), drawn uniformly per item.

    size: (width, height) of the floor including the outer walls (m). wall: wall thickness (m).
    corridors: 1 (one corridor along x) or 2 (plus one along y); 0 = draw 1 or 2 from the seed.
    corridor_width, room_width (along the corridor), door_width: m. furniture_per_room: (min, max) count.
    furniture_size: edge length range of a box (m). unknown_share: probability that a piece of furniture is
    missing from the robot's map (known: false). side_door_share: probability that a room next to the second
    corridor also gets a door onto it. clearance: m, the validity clearance along the route (see module doc);
    endpoint_clearance: m, the clearance of the start and goal. resolution: m per cell of the check.
    prior_noise: the scene's prior.noise section. max_attempts: layouts drawn before giving up.
    """

    size: tuple[float, float] = (20.0, 14.0)
    wall: float = 0.15
    corridors: int = 0
    corridor_width: tuple[float, float] = (1.8, 2.6)
    room_width: tuple[float, float] = (3.0, 6.0)
    door_width: tuple[float, float] = (0.8, 1.5)
    furniture_per_room: tuple[int, int] = (0, 3)
    furniture_size: tuple[float, float] = (0.4, 1.6)
    unknown_share: float = 0.0
    side_door_share: float = 0.5
    clearance: float = 0.47
    endpoint_clearance: float = 0.6
    resolution: float = 0.05
    time_limit_base: float = 60.0  # s
    time_limit_per_metre: float = 5.0  # s per metre of Manhattan distance start -> goal
    prior_noise: dict[str, Any] = field(default_factory=lambda: {"prob_sigma": 0.02, "holes": 0.01})
    max_attempts: int = 100

    def __post_init__(self) -> None:
        w, h = self.size
        require(self.wall > 0, "wall", "must be positive")
        require(self.corridors in (0, 1, 2), "corridors", "must be 1, 2 or 0 (drawn from the seed)")
        for name in ("corridor_width", "room_width", "door_width", "furniture_size"):
            lo, hi = getattr(self, name)
            require(0 < lo <= hi, name, f"needs 0 < low <= high, got {[lo, hi]}")
        lo_n, hi_n = self.furniture_per_room
        require(0 <= lo_n <= hi_n, "furniture_per_room", f"needs 0 <= min <= max, got {[lo_n, hi_n]}")
        require(self.door_width[1] + 0.6 <= self.room_width[0], "door_width", "must leave 0.3 m jambs")
        min_h = 2 * (self.room_width[0] + 2 * self.wall) + self.corridor_width[1]
        min_w = 2 * (self.room_width[0] + 2 * self.wall) + self.corridor_width[1]
        require(h >= min_h, "size", f"height must be at least {min_h:g} m for two bands of rooms")
        require(w >= min_w, "size", f"width must be at least {min_w:g} m")
        require(0 <= self.unknown_share <= 1, "unknown_share", "must be within [0, 1]")
        require(0 <= self.side_door_share <= 1, "side_door_share", "must be within [0, 1]")
        require(self.clearance > 0, "clearance", "must be positive")
        require(self.endpoint_clearance >= self.clearance, "endpoint_clearance", "must be >= clearance")
        require(0 < self.resolution <= 0.2, "resolution", "must be within (0, 0.2] m")
        require(self.time_limit_base > 0 and self.time_limit_per_metre >= 0, "time_limit_base", "must be > 0")
        require(self.max_attempts >= 1, "max_attempts", "must be >= 1")


@dataclass(frozen=True)
class Room:
    """A room: its interior (inside the walls) and the corridor side it opens on."""

    index: int
    rect: Rect

    def contains(self, x: float, y: float) -> bool:
        x0, y0, x1, y1 = self.rect
        return x0 <= x <= x1 and y0 <= y <= y1


@dataclass(frozen=True)
class Door:
    """A doorway: the gap cut into a wall. axis "x": the wall runs along x (the gap spans x in
    [lo, lo + width] at the wall's y range); "y": along y. rect: the gap's footprint (m)."""

    room: int
    axis: Literal["x", "y"]
    lo: float
    width: float
    rect: Rect


@dataclass(frozen=True)
class Furniture:
    rect: Rect
    name: str
    known: bool = True


@dataclass(frozen=True)
class OfficeLayout:
    """One generated office. bounds: (0, 0, W, H). corridors: their free rectangles. walls: what the
    rasterizer and the simulator get (doors already cut out). start: (x, y, theta); goal: (x, y)."""

    seed: int
    params: OfficeParams
    bounds: Rect
    corridors: tuple[Rect, ...]
    rooms: tuple[Room, ...]
    doors: tuple[Door, ...]
    walls: tuple[Rect, ...]
    furniture: tuple[Furniture, ...]
    start: tuple[float, float, float]
    goal: tuple[float, float]
    start_room: int
    goal_room: int
    attempts: int

    def truth_map(self) -> OccupancyGrid:
        """The ground truth at the check's resolution: walls and all furniture."""
        return truth_grid(self.walls, self.furniture, self.bounds, self.params.resolution)

    def room_of(self, x: float, y: float) -> int | None:
        """The index of the room holding (x, y), None in a corridor."""
        return next((r.index for r in self.rooms if r.contains(x, y)), None)

    def scene_dict(self) -> dict[str, Any]:
        """The scene for scene_from_dict, with the paper's stack like the paper's scenes (an override may
        choose another)."""
        p = self.params
        widths = ", ".join(f"{d.width:.2f}" for d in self.doors)
        manhattan = abs(self.goal[0] - self.start[0]) + abs(self.goal[1] - self.start[1])
        return {
            "name": f"office{self.seed}",
            "description": (
                f"generated office (seed {self.seed}): {len(self.corridors)} corridor(s), "
                f"{len(self.rooms)} rooms, doors {widths} m; start in room {self.start_room}, "
                f"goal in room {self.goal_room}"
            ),
            "seed": 0,
            "stack": OFFICE_STACK,
            "world": {
                "bounds": list(self.bounds),
                "walls": [list(w) for w in self.walls],
                "obstacles": [
                    {"name": f.name, "rect": list(f.rect), "known": f.known} for f in self.furniture
                ],
            },
            "start": list(self.start),
            "goal": list(self.goal),
            "time_limit": round(p.time_limit_base + p.time_limit_per_metre * manhattan, 1),
            "prior": {"resolution": p.resolution, "noise": dict(p.prior_noise)},
        }


# ----------------------------------------------------------------------------------------------------------
# Public entry points
# ----------------------------------------------------------------------------------------------------------


def office(seed: int, *, size: tuple[float, float] = OfficeParams.size, **params: Any) -> dict[str, Any]:
    """A generated office as a scene dict (see module doc). ``params``: any field of :class:`OfficeParams`.
    Bad parameters raise BadInput naming the field."""
    return office_layout(seed, size=size, **params).scene_dict()


def office_layout(seed: int, *, size: tuple[float, float] = OfficeParams.size, **params: Any) -> OfficeLayout:
    """The office of ``seed`` as an :class:`OfficeLayout`; resampled until valid (see module doc)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise BadInput("office", "seed", f"must be an integer >= 0, got {seed!r}")
    p = _parse(OfficeParams, {"size": list(size), **params})
    rng = np.random.default_rng([int(seed), 0x0FF1CE])
    for attempt in range(1, p.max_attempts + 1):
        layout = _draw_layout(int(seed), p, rng, attempt)
        if layout is not None:
            return layout
    raise BadInput("office", "max_attempts", f"no valid office for seed {seed} in {p.max_attempts} attempts")


def parse_office_ref(ref: str) -> int | None:
    """``"office:7"`` -> 7; None when ``ref`` is not an office reference. BadInput for "office:x"."""
    if not ref.startswith(OFFICE_PREFIX):
        return None
    text = ref[len(OFFICE_PREFIX) :]
    if not text.isdigit():
        raise BadInput(ref, None, "a generated scene is office:<seed> with an integer seed >= 0")
    return int(text)


def truth_grid(
    walls: Sequence[Rect], furniture: Sequence[Furniture], bounds: Rect, resolution: float
) -> OccupancyGrid:
    """Walls and all furniture rasterized like Scene.truth_map does (a cell touched by a box is occupied)."""
    return rasterize_rects([*walls, *(f.rect for f in furniture)], resolution, bounds)


def _parse(cls: type[OfficeParams], mapping: Mapping[str, Any]) -> OfficeParams:
    try:
        return parse_params(cls, mapping)
    except BadInput as exc:
        raise exc.located("office") from None


# ----------------------------------------------------------------------------------------------------------
# The steps of one draw
# ----------------------------------------------------------------------------------------------------------


@dataclass
class _Plan:
    """Mutable scratch state of one draw: walls as (axis, fixed_lo, fixed_hi, span_lo, span_hi) with their
    openings, rooms with the walls their doors may go in."""

    walls: list[tuple[str, float, float, float, float]] = field(default_factory=list)
    openings: dict[int, list[tuple[float, float]]] = field(default_factory=dict)
    rooms: list[Room] = field(default_factory=list)
    door_walls: list[list[tuple[int, float]]] = field(default_factory=list)  # per room: (wall id, bias)
    doors: list[Door] = field(default_factory=list)
    corridors: list[Rect] = field(default_factory=list)

    def add_wall(self, axis: str, f0: float, f1: float, s0: float, s1: float) -> int:
        self.walls.append((axis, f0, f1, s0, s1))
        self.openings[len(self.walls) - 1] = []
        return len(self.walls) - 1


def _draw_layout(seed: int, p: OfficeParams, rng: np.random.Generator, attempt: int) -> OfficeLayout | None:
    W, H = p.size
    t = p.wall
    plan = _Plan()
    n_corr = p.corridors or int(rng.integers(1, 3))
    cw = rng.uniform(*p.corridor_width)
    cy = rng.uniform(t + p.room_width[0] + t, H - t - p.room_width[0] - t - cw)
    plan.corridors.append((t, cy, W - t, cy + cw))
    # the outer walls, then the two walls of the corridor along x
    for f0, f1 in ((0.0, t), (H - t, H)):
        plan.add_wall("x", f0, f1, 0.0, W)
    for f0, f1 in ((0.0, t), (W - t, W)):
        plan.add_wall("y", f0, f1, t, H - t)
    south = plan.add_wall("x", cy - t, cy, t, W - t)
    north = plan.add_wall("x", cy + cw, cy + cw + t, t, W - t)
    x_segments = [(t, W - t)]
    side_walls: tuple[int, int] | None = None
    if n_corr == 2:
        vw = rng.uniform(*p.corridor_width)
        vx = rng.uniform(W / 3.0, 2.0 * W / 3.0 - vw)
        plan.corridors.append((vx, t, vx + vw, H - t))
        for wid in (south, north):  # the second corridor crosses the first
            plan.openings[wid].append((vx, vx + vw))
        # its walls, split by the first corridor
        west_lo = plan.add_wall("y", vx - t, vx, t, cy - t)
        west_hi = plan.add_wall("y", vx - t, vx, cy + cw + t, H - t)
        east_lo = plan.add_wall("y", vx + vw, vx + vw + t, t, cy - t)
        east_hi = plan.add_wall("y", vx + vw, vx + vw + t, cy + cw + t, H - t)
        x_segments = [(t, vx - t), (vx + vw + t, W - t)]
        side_walls = (west_lo, west_hi, east_lo, east_hi)  # type: ignore[assignment]
    bands = (("south", t, cy - t, south), ("north", cy + cw + t, H - t, north))
    for _, y0, y1, corridor_wall in bands:
        for si, (x0, x1) in enumerate(x_segments):
            _partition_band(plan, p, rng, (x0, y0, x1, y1), corridor_wall)
            if side_walls is not None:
                # the room of this band segment that touches the second corridor
                room = plan.rooms[-1] if si == 0 else _first_room_in(plan, x0, y0)
                wid = side_walls[(0 if si == 0 else 2) + (0 if y1 <= cy else 1)]
                if rng.random() < p.side_door_share:
                    plan.door_walls[room.index].append((wid, 0.0))
    _cut_doors(plan, p, rng)
    walls = tuple(_wall_rects(plan))
    furniture = tuple(_place_furniture(plan, p, rng))
    bounds: Rect = (0.0, 0.0, float(W), float(H))
    grid = truth_grid(walls, furniture, bounds, p.resolution)
    ends = _choose_endpoints(grid, plan.rooms, p, rng)
    if ends is None:
        return None
    (sx, sy, sr), (gx, gy, gr) = ends
    theta = float(rng.uniform(-math.pi, math.pi))
    return OfficeLayout(
        seed=seed,
        params=p,
        bounds=bounds,
        corridors=tuple(plan.corridors),
        rooms=tuple(plan.rooms),
        doors=tuple(plan.doors),
        walls=walls,
        furniture=furniture,
        start=(_r(sx), _r(sy), _r(theta)),
        goal=(_r(gx), _r(gy)),
        start_room=sr,
        goal_room=gr,
        attempts=attempt,
    )


def _r(v: float) -> float:
    """Rounded to the millimetre (keeps the scene YAML readable)."""
    return round(float(v), 3)


def _first_room_in(plan: _Plan, x0: float, y0: float) -> Room:
    return next(r for r in plan.rooms if abs(r.rect[0] - x0) < 1e-3 and abs(r.rect[1] - y0) < 1e-3)


def _partition_band(
    plan: _Plan, p: OfficeParams, rng: np.random.Generator, band: Rect, corridor_wall: int
) -> None:
    """Split a band (x0, y0, x1, y1) of floor into rooms along x with partition walls between them; each
    room gets a door in the corridor wall."""
    x0, y0, x1, y1 = band
    lo, hi = p.room_width
    t = p.wall
    x = x0
    while x1 - x >= 2 * lo + t:
        width = min(rng.uniform(lo, hi), x1 - x - lo - t)
        _add_room(plan, (x, y0, x + width, y1), corridor_wall)
        plan.add_wall("y", x + width, x + width + t, y0, y1)
        x += width + t
    _add_room(plan, (x, y0, x1, y1), corridor_wall)


def _add_room(plan: _Plan, rect: Rect, corridor_wall: int) -> None:
    plan.rooms.append(Room(len(plan.rooms), tuple(_r(v) for v in rect)))  # type: ignore[arg-type]
    plan.door_walls.append([(corridor_wall, 0.0)])


def _cut_doors(plan: _Plan, p: OfficeParams, rng: np.random.Generator) -> None:
    """One doorway per (room, wall) pair: width drawn per door, placed along the room's side of the wall
    with 0.3 m jambs at least."""
    jamb = 0.3
    for room in plan.rooms:
        for wid, _ in plan.door_walls[room.index]:
            axis, f0, f1, _, _ = plan.walls[wid]
            rx0, ry0, rx1, ry1 = room.rect
            s0, s1 = (rx0, rx1) if axis == "x" else (ry0, ry1)
            width = float(rng.uniform(*p.door_width))
            if s1 - s0 < width + 2 * jamb:
                width = s1 - s0 - 2 * jamb
            lo = float(rng.uniform(s0 + jamb, s1 - jamb - width))
            plan.openings[wid].append((lo, lo + width))
            rect: Rect = (lo, f0, lo + width, f1) if axis == "x" else (f0, lo, f1, lo + width)
            plan.doors.append(Door(room.index, axis, _r(lo), _r(width), tuple(_r(v) for v in rect)))  # type: ignore[arg-type]


def _wall_rects(plan: _Plan) -> list[Rect]:
    """Each wall as rectangles with its openings cut out."""
    out: list[Rect] = []
    for wid, (axis, f0, f1, s0, s1) in enumerate(plan.walls):
        cuts = sorted(plan.openings[wid])
        pos = s0
        pieces = []
        for c0, c1 in cuts:
            if c0 > pos:
                pieces.append((pos, c0))
            pos = max(pos, c1)
        if s1 > pos:
            pieces.append((pos, s1))
        for a, b in pieces:
            if b - a < 1e-6:
                continue
            r = (a, f0, b, f1) if axis == "x" else (f0, a, f1, b)
            out.append(tuple(_r(v) for v in r))  # type: ignore[arg-type]
    return out


def _door_keepout(door: Door, depth: float = 1.2, margin: float = 0.3) -> Rect:
    """The floor in front of and behind a doorway that furniture must leave free."""
    x0, y0, x1, y1 = door.rect
    if door.axis == "x":
        return (x0 - margin, y0 - depth, x1 + margin, y1 + depth)
    return (x0 - depth, y0 - margin, x1 + depth, y1 + margin)


def _overlaps(a: Rect, b: np.ndarray) -> np.ndarray:
    """(K,) bool: rectangle a overlaps each rectangle of b (K, 4)."""
    b = np.asarray(b, dtype=float).reshape(-1, 4)
    return (a[0] < b[:, 2]) & (b[:, 0] < a[2]) & (a[1] < b[:, 3]) & (b[:, 1] < a[3])


def _place_furniture(plan: _Plan, p: OfficeParams, rng: np.random.Generator) -> list[Furniture]:
    """Boxes inside each room, clear of every doorway's keep-out zone and of each other (0.6 m gaps or
    touching a wall). A box that finds no place in 20 draws is left out."""
    keepouts = np.array([_door_keepout(d) for d in plan.doors], dtype=float).reshape(-1, 4)
    out: list[Furniture] = []
    gap = 0.6
    for room in plan.rooms:
        rx0, ry0, rx1, ry1 = room.rect
        n = int(rng.integers(p.furniture_per_room[0], p.furniture_per_room[1] + 1))
        placed: list[Rect] = []
        for k in range(n):
            for _ in range(20):
                sx, sy = rng.uniform(*p.furniture_size, size=2)
                if sx > rx1 - rx0 - 1.0 or sy > ry1 - ry0 - 1.0:
                    continue
                x = float(rng.uniform(rx0, rx1 - sx))
                y = float(rng.uniform(ry0, ry1 - sy))
                box = (x, y, x + sx, y + sy)
                grown = (x - gap, y - gap, x + sx + gap, y + sy + gap)
                if _overlaps(box, keepouts).any() or (placed and _overlaps(grown, np.array(placed)).any()):
                    continue
                placed.append(box)
                known = not (rng.random() < p.unknown_share)
                out.append(Furniture(tuple(_r(v) for v in box), f"room{room.index}_item{k}", known))  # type: ignore[arg-type]
                break
    return out


def _choose_endpoints(
    grid: OccupancyGrid, rooms: Sequence[Room], p: OfficeParams, rng: np.random.Generator
) -> tuple[tuple[float, float, int], tuple[float, float, int]] | None:
    """Start and goal in two different rooms, both in the one connected region of cells with clearance >=
    p.clearance, each with clearance >= p.endpoint_clearance. None when this layout has no such pair."""
    dist = grid.distance_field(threshold=0.5)
    labels, _ = ndimage.label(dist >= p.clearance, structure=np.ones((3, 3), dtype=bool))
    centres = grid.cell_to_world(np.stack(np.indices(grid.shape), axis=-1))
    good = dist >= p.endpoint_clearance
    room_cells = []
    for room in rooms:
        x0, y0, x1, y1 = room.rect
        inside = (
            (centres[..., 0] > x0) & (centres[..., 0] < x1) & (centres[..., 1] > y0) & (centres[..., 1] < y1)
        )
        room_cells.append(np.flatnonzero(inside & good))
    order = rng.permutation(len(rooms))
    for a in order:
        if room_cells[a].size == 0:
            continue
        s = int(rng.choice(room_cells[a]))
        lab = labels.flat[s]
        others = _far_first(
            rooms, int(a), [b for b in range(len(rooms)) if b != a and room_cells[b].size], rng
        )
        for b in others:
            cand = room_cells[b][labels.flat[room_cells[b]] == lab]
            if cand.size:
                g = int(rng.choice(cand))
                sxy = centres.reshape(-1, 2)[s]
                gxy = centres.reshape(-1, 2)[g]
                return (float(sxy[0]), float(sxy[1]), int(a)), (float(gxy[0]), float(gxy[1]), int(b))
    return None


def _far_first(rooms: Sequence[Room], a: int, others: list[int], rng: np.random.Generator) -> list[int]:
    """``others`` in a random order that favours rooms far from room ``a`` (weights: squared distance
    between the room centres), so start and goal are seldom next door to each other."""
    if not others:
        return []
    centre = np.array([[(r.rect[0] + r.rect[2]) / 2, (r.rect[1] + r.rect[3]) / 2] for r in rooms])
    w = np.sum((centre[others] - centre[a]) ** 2, axis=1) + 1e-9
    return [others[i] for i in rng.choice(len(others), size=len(others), replace=False, p=w / w.sum())]


def layout_summary(layout: OfficeLayout) -> dict[str, Any]:
    """A JSON-friendly summary (for docs and debugging)."""
    return {
        "seed": layout.seed,
        "corridors": len(layout.corridors),
        "rooms": len(layout.rooms),
        "doors": [asdict(d) for d in layout.doors],
        "furniture": len(layout.furniture),
        "attempts": layout.attempts,
    }
