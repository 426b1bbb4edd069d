"""Synthetic maps for the clearance rule's figures, tests and benchmarks: a wall with one gap, a walled corridor
filled with posts, and a large map whose only route is a long narrow corridor. Every gap is a whole number of
cells wide (the rectangles sit on cell edges), so "a 0.6 m gap" is exactly 0.6 m on the grid.

Frames and units: ``map`` frame, metres; (x_min, y_min, x_max, y_max) rectangles.
"""

from __future__ import annotations

import numpy as np

from ..geometry import Pose2
from ..grid import OccupancyGrid, rasterize_rects

WALL = 0.1  # m, thickness of the synthetic walls


def gap_map(gap: float, res: float = 0.05, length: float = 8.0, width: float = 4.0) -> OccupancyGrid:
    """A length x width m room cut in two by a wall at x = length / 2 with one gap of ``gap`` m (rounded to
    whole cells) about y = width / 2, its edges on cell edges. Plan from :func:`gap_query`."""
    x = length / 2
    lo = res * round((width / 2 - gap / 2) / res)  # on a cell edge: the gap is round(gap / res) cells
    hi = lo + res * round(gap / res)
    rects = _frame(length, width) + [
        (x - WALL / 2, 0.0, x + WALL / 2, lo),
        (x - WALL / 2, hi, x + WALL / 2, width),
    ]
    return rasterize_rects(rects, res, (0.0, 0.0, length, width))


def gap_query(length: float = 8.0, width: float = 4.0) -> tuple[Pose2, Pose2]:
    """Start and goal either side of :func:`gap_map`'s wall, 2.5 m from it, facing along x."""
    return Pose2(length / 2 - 2.5, width / 2, 0.0), Pose2(length / 2 + 2.5, width / 2)


def post_field(
    gap: float,
    res: float = 0.05,
    rows: int = 3,
    post: float = 0.2,
    corridor: float = 4.0,
) -> tuple[OccupancyGrid, Pose2, Pose2]:
    """A walled corridor (``corridor`` m wide, 6 + 2 rows m long, closed at both ends) with ``rows`` rows of
    square posts (``post`` m) across it, neighbouring posts ``gap`` m apart (the rows staggered by half a
    pitch, so a route must weave; the gaps between a row's end posts and the walls are between gap and
    gap + pitch wide), start before the field, goal beyond it."""
    pitch = post + gap
    length = 6.0 + 2.0 * rows  # rows 2 m apart from x = 3 m, 3 m of floor beyond the last
    rects = _frame(length, corridor)
    x0 = 3.0
    for i in range(rows):
        x = x0 + i * 2.0
        shift = res * round(0.5 * pitch * (i % 2) / res)  # on cell edges: every gap is whole cells
        y = WALL + gap + shift
        while y + post <= corridor - WALL - 1e-9:
            rects.append((x, y, x + post, y + post))
            y += pitch
    grid = rasterize_rects(rects, res, (0.0, 0.0, length, corridor))
    return grid, Pose2(1.2, corridor / 2, 0.0), Pose2(length - 1.2, corridor / 2)


def long_narrow_route(
    gap: float = 0.75, res: float = 0.05, cells: tuple[int, int] = (1000, 1700)
) -> tuple[OccupancyGrid, Pose2, Pose2]:
    """A map of ``cells`` (rows, cols) whose halves (bottom, top) are separated by two walls along its width;
    the only way across is the corridor ``gap`` m wide between them, entered at the right end from below and
    left at the left end upwards. Start and goal sit in the open halves at the left, so the route is about
    twice the map's width."""
    h, w = cells[0] * res, cells[1] * res
    mid = h / 2
    t = WALL
    lo = res * round((mid - gap / 2 - t) / res)  # on a cell edge: the corridor is round(gap / res) cells
    hi = lo + 2 * t + res * round(gap / res)  # the corridor runs along y in [lo + t, hi - t]
    rects = _frame(w, h) + [
        (0.0, lo, w - 2.0, lo + t),  # lower corridor wall, open at the right end
        (2.0, hi - t, w, hi),  # upper corridor wall, open at the left end
    ]
    grid = rasterize_rects(rects, res, (0.0, 0.0, w, h))
    return grid, Pose2(1.5, 1.5, 0.0), Pose2(1.5, h - 1.5)


def _frame(length: float, width: float) -> list[tuple[float, float, float, float]]:
    t = WALL
    return [
        (0, 0, length, t),
        (0, width - t, length, width),
        (0, 0, t, width),
        (length - t, 0, length, width),
    ]


def narrowest_gap(grid: OccupancyGrid) -> float:
    """Twice the smallest distance-field value (m) among the cells where it is a local maximum across x or y
    (a rough gauge of the narrowest passage, for the figures' captions)."""
    f = grid.distance_field()
    ridge = (f[1:-1, 1:-1] >= f[1:-1, :-2]) & (f[1:-1, 1:-1] >= f[1:-1, 2:])
    return float(2.0 * np.min(f[1:-1, 1:-1][ridge & (f[1:-1, 1:-1] > 0)]))
