"""A vectorized numpy ray caster on an :class:`~gridnav_bullet.grid.OccupancyGrid`.

It synthesizes lidar scans without physics, for tests and offline use. The algorithm is the exact grid
traversal of Amanatides and Woo ("A fast voxel traversal algorithm", 1987): each ray walks from cell to
cell across the nearer cell boundary, so the range it returns is the exact distance to the boundary of the
first occupied cell it enters. All rays advance together; the only Python loop is over traversal steps
(at most about 2 * range_max / resolution + 2 of them), never over rays.

Conventions: metres and radians, the ``map`` frame; a ray that leaves the map or travels ``range_max``
without entering an occupied cell has no return (``inf``); a ray that starts inside an occupied cell
returns 0.
"""

from __future__ import annotations

import numpy as np

from ..geometry import Pose2
from ..grid import PAPER_THRESHOLD, OccupancyGrid
from ..interfaces import Scan


def cast_rays(
    grid: OccupancyGrid,
    origins: np.ndarray,
    angles: np.ndarray,
    range_max: float,
    *,
    threshold: float = PAPER_THRESHOLD,
) -> np.ndarray:
    """Cast R rays through the grid.

    origins: (R, 2) ray starts in the map frame (m); angles: (R,) ray directions in the map frame (rad).
    range_max: the longest range that counts as a return (m). A cell blocks a ray when p >= threshold.
    Returns (R,) float64 ranges in metres; ``inf`` = no return (out of range or off the map).
    """
    origins = np.asarray(origins, dtype=float).reshape(-1, 2)
    angles = np.broadcast_to(np.asarray(angles, dtype=float), (origins.shape[0],))
    occ = grid.occupied(threshold)
    inv_res = 1.0 / grid.resolution
    # work in cell units: the cell (row, col) spans [col, col + 1) x [row, row + 1)
    gx = (origins[:, 0] - grid.origin[0]) * inv_res
    gy = (origins[:, 1] - grid.origin[1]) * inv_res
    dx, dy = np.cos(angles), np.sin(angles)
    col = np.floor(gx).astype(np.int64)
    row = np.floor(gy).astype(np.int64)
    step_c = np.where(dx >= 0.0, 1, -1)
    step_r = np.where(dy >= 0.0, 1, -1)
    t_delta_c, t_max_c = _axis_crossings(gx, col, dx)
    t_delta_r, t_max_r = _axis_crossings(gy, row, dy)
    t_limit = range_max * inv_res

    ranges = np.full(origins.shape[0], np.inf)
    inside = (row >= 0) & (row < grid.height) & (col >= 0) & (col < grid.width)
    starts_blocked = np.zeros_like(inside)
    starts_blocked[inside] = occ[row[inside], col[inside]]
    ranges[starts_blocked] = 0.0
    active = np.flatnonzero(inside & ~starts_blocked)
    while active.size:
        across_c = t_max_c[active] < t_max_r[active]
        t_enter = np.where(across_c, t_max_c[active], t_max_r[active])
        ac, ar = active[across_c], active[~across_c]
        col[ac] += step_c[ac]
        t_max_c[ac] += t_delta_c[ac]
        row[ar] += step_r[ar]
        t_max_r[ar] += t_delta_r[ar]
        r, c = row[active], col[active]
        on_map = (r >= 0) & (r < grid.height) & (c >= 0) & (c < grid.width) & (t_enter <= t_limit)
        hit = np.zeros_like(on_map)
        hit[on_map] = occ[r[on_map], c[on_map]]
        ranges[active[hit]] = t_enter[hit] * grid.resolution
        active = active[on_map & ~hit]
    return ranges


def _axis_crossings(g: np.ndarray, cell: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Along one axis: the ray parameter between two cell boundaries (t_delta) and to the first one
    (t_max), in cells of travel; ``inf`` for rays parallel to the boundaries."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t_delta = np.where(d != 0.0, np.abs(1.0 / d), np.inf)
        to_boundary = np.where(d > 0.0, cell + 1.0 - g, g - cell)
        t_max = np.where(d != 0.0, to_boundary * t_delta, np.inf)
    return t_delta, t_max


def synthesize_scan(
    grid: OccupancyGrid,
    pose: Pose2,
    angles: np.ndarray,
    *,
    range_max: float,
    range_min: float = 0.0,
    sensor_pose: Pose2 | None = None,
    stamp: float = 0.0,
    threshold: float = PAPER_THRESHOLD,
) -> Scan:
    """A noiseless scan seen from base pose ``pose`` (map frame).

    angles: (B,) beam bearings in the laser frame (rad); sensor_pose: the laser in base_link (None: at
    base_link). Returns a :class:`Scan` whose ranges are measured from the laser origin (inf = no return).
    """
    sensor_pose = sensor_pose if sensor_pose is not None else Pose2(0.0, 0.0, 0.0)
    angles = np.asarray(angles, dtype=float)
    laser = pose.compose(sensor_pose)
    origins = np.broadcast_to([laser.x, laser.y], (angles.size, 2))
    ranges = cast_rays(grid, origins, laser.theta + angles, range_max, threshold=threshold)
    return Scan(stamp, angles, ranges, range_min, range_max, sensor_pose)
