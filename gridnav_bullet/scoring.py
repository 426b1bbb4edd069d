"""Benchmark scores of a run: the BARN Challenge's score and SPL (success weighted by path length).

A scene asks for them in its ``scoring`` section (:class:`ScoringSpec`); scenes without one get none, so
their run records stay as they are. docs/barn.md explains both.

- The BARN score of one run: ``success * T / clip(t, lo * T, hi * T)`` with the optimal time
  ``T = L / optimal_speed``, ``L`` the length of the reference path (start and goal included), ``t`` the
  time the run took to come within the goal tolerance, and (lo, hi) = ``time_clip``; the challenge's
  values are 2 m/s and (2, 8).
- SPL: ``success * S / max(P, S)`` with ``P`` the length the robot drove and ``S`` the shortest
  collision-free route from the start to within the goal tolerance of the goal (where a success ends):
  :func:`shortest_route_length`, a 16-connected grid search over the cells whose clearance (the ground
  truth's distance field, as the scene loader measures the start's) is at least the body's inradius. Its moves are straight segments between cell centres at
  the 16 headings of a 5x5 neighbourhood, so it is at most about 2.8 % longer than the true shortest route
  at that clearance.

Units: metres and seconds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from .grid import OccupancyGrid
from .params import require


@dataclass(frozen=True)
class ScoringSpec:
    """The scores a scene's runs carry (none by default).

    reference_path: [[x, y], ...] m, a route from the start to the goal whose length L sets the BARN
    score's optimal time (empty: no BARN score). optimal_speed (m/s): the optimal time is L / optimal_speed.
    time_clip: (low, high), the multiples of the optimal time the run's time is clipped to. spl: give SPL,
    with the shortest route from a grid search at the body's inradius."""

    reference_path: tuple[tuple[float, float], ...] = ()
    optimal_speed: float = 2.0
    time_clip: tuple[float, float] = (2.0, 8.0)
    spl: bool = False

    def __post_init__(self) -> None:
        require(len(self.reference_path) != 1, "reference_path", "needs at least two points")
        require(self.optimal_speed > 0, "optimal_speed", "must be positive")
        require(0 < self.time_clip[0] <= self.time_clip[1], "time_clip", "needs 0 < low <= high")

    @property
    def defined(self) -> bool:
        """True when the scene asks for a score."""
        return bool(self.reference_path) or self.spl


def path_length(xy: Sequence[Sequence[float]] | np.ndarray) -> float:
    """m: the length of a polyline (N, 2)."""
    a = np.asarray(xy, dtype=float).reshape(-1, 2)
    return float(np.sum(np.linalg.norm(np.diff(a, axis=0), axis=1))) if len(a) > 1 else 0.0


def barn_score(
    success: bool,
    time: float,
    reference_length: float,
    optimal_speed: float = 2.0,
    time_clip: tuple[float, float] = (2.0, 8.0),
) -> float:
    """The BARN Challenge's score of one run (see the module's docstring)."""
    if not success:
        return 0.0
    optimal = reference_length / optimal_speed
    return float(optimal / min(max(time, time_clip[0] * optimal), time_clip[1] * optimal))


def spl(success: bool, driven: float, shortest: float) -> float:
    """Success weighted by path length: S / max(P, S) for a success, 0 otherwise."""
    if not success:
        return 0.0
    return float(shortest / max(driven, shortest)) if shortest > 0 else 1.0


#: the moves of the route search: the 16 headings of a 5x5 neighbourhood, (d_row, d_col)
_MOVES = ((0, 1), (1, 0), (1, 1), (1, -1), (1, 2), (2, 1), (2, -1), (1, -2))


def shortest_route_length(
    grid: OccupancyGrid,
    start: tuple[float, float],
    goal: tuple[float, float],
    clearance: float,
    threshold: float = 0.65,
    goal_radius: float = 0.0,
) -> float:
    """m: the shortest route from the cell of ``start`` to the goal through cells with distance-field
    clearance >= ``clearance`` (cells with p >= ``threshold`` are occupied), moving between cell centres in
    16 directions; a move is allowed when every cell it crosses is passable. The route ends at the first
    passable cell whose centre lies within ``goal_radius`` of the goal (0: at the goal's cell, plus its
    offset from that cell's centre); the start's offset from its cell's centre is added. inf when no route
    exists or the start's cell is not passable."""
    free = grid.distance_field(threshold) >= clearance
    h, w = free.shape
    res = grid.resolution
    ends = grid.world_to_cell(np.array([start, goal], dtype=float))
    if not (grid.in_bounds(ends[0]) and free[ends[0][0], ends[0][1]]):
        return math.inf
    rows, cols, lens = [], [], []
    idx = np.arange(h * w).reshape(h, w)
    for dr, dc in _MOVES:
        ok = _move_ok(free, dr, dc)
        r, c = np.nonzero(ok)
        rows.append(idx[r, c])
        cols.append(idx[r + dr, c + dc])
        lens.append(np.full(len(r), math.hypot(dr, dc) * res))
    graph = sparse.csr_matrix(
        (np.concatenate(lens), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w)
    )
    d = csgraph.dijkstra(graph, directed=False, indices=int(idx[ends[0][0], ends[0][1]])).reshape(h, w)
    centres = grid.cell_to_world(ends)
    lead = float(np.linalg.norm(centres[0] - start))
    if goal_radius > 0.0:
        cy = grid.origin[1] + (np.arange(h) + 0.5) * res
        cx = grid.origin[0] + (np.arange(w) + 0.5) * res
        near = np.hypot(cx[None, :] - goal[0], cy[:, None] - goal[1]) <= goal_radius
        best = float(d[near & free].min()) if np.any(near & free) else math.inf
        return best + lead if math.isfinite(best) else math.inf
    if not (grid.in_bounds(ends[1]) and free[ends[1][0], ends[1][1]]):
        return math.inf
    best = float(d[ends[1][0], ends[1][1]])
    return best + lead + float(np.linalg.norm(centres[1] - goal)) if math.isfinite(best) else math.inf


def _move_ok(free: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """(H, W) bool: a move by (dr, dc) from each cell stays on the map and crosses passable cells only
    (for a diagonal both side cells, for a knight's move the four cells its segment passes through)."""
    h, w = free.shape
    ok = np.zeros_like(free)
    r0, r1 = 0, h - dr
    c0, c1 = max(0, -dc), min(w, w - dc)
    if r1 <= r0 or c1 <= c0:
        return ok
    through = [(0, 0), (dr, dc)]
    if abs(dr) + abs(dc) == 2:  # diagonal: both side cells
        through += [(dr, 0), (0, dc)]
    elif abs(dr) + abs(dc) == 3:  # knight's move: the cells its segment crosses
        sr, sc = (1 if dr > 0 else 0), (1 if dc > 0 else -1 if dc < 0 else 0)
        if abs(dr) == 2:
            through += [(1, 0), (1, dc)]
        else:
            through += [(0, sc), (sr, dc - sc)]
    ok[r0:r1, c0:c1] = True
    for a, b in through:
        ok[r0:r1, c0:c1] &= free[r0 + a : r1 + a, c0 + b : c1 + b]
    return ok
