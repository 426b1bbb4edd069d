"""Node inflation (paper Table 1, corrected as in DESIGN.md 1.3).

Each node n gets the largest precision P_n in {step, 2 step, ..., 1} whose circle C(n, P_n R) is free, where
"free" means no occupied cell square (and nothing beyond the map border) meets the closed disk of radius
P_n R. Candidates are tested BEFORE P is raised (the printed loop raises first and tests later). P_n never
drops below ``step``, Table 1's starting value, even when that first circle is not free; the planners only
produce nodes whose clearance exceeds it. The node's speed is P_n * S_max.
"""

from __future__ import annotations

import numpy as np

from ..grid import OccupancyGrid
from .fields import obstacle_distance


def precision_candidates(step: float) -> np.ndarray:
    """(K,) increasing candidate precisions step, 2 step, ... capped at 1 (1 is always the last one)."""
    k = int(np.floor(1.0 / step + 1e-9))
    cands = step * np.arange(1, k + 1)
    return cands if np.isclose(cands[-1], 1.0) else np.append(cands, 1.0)


def inflate_precisions(grid: OccupancyGrid, xy: np.ndarray, robot_size: float, step: float) -> np.ndarray:
    """(N,) P_n for the (N, 2) node positions (m). robot_size: R (m). step: the precision increment."""
    cands = precision_candidates(step)
    dist = obstacle_distance(grid, xy, robot_size + grid.resolution)  # (N,) m, capped above R
    free = cands[None, :] * robot_size < dist[:, None]  # (N, K); nested circles, so monotone in K
    n_free = np.sum(np.cumprod(free, axis=1), axis=1)
    return np.where(n_free > 0, cands[np.maximum(n_free - 1, 0)], cands[0])


def tunnel_precisions(
    grid: OccupancyGrid,
    xy: np.ndarray,
    robot_size: float,
    step: float,
    body_offset: float,
    spacing: float,
) -> np.ndarray:
    """(N,) P_n for the (N, 2) path nodes when P_n R is the slack of the robot's CENTRE (the tunnel radius).

    The literal Table 1 asks for a free circle of radius P_n R around the node, as if the robot were a point;
    the tunnel controller then lets the estimate wander P_n R off the segment, so the body's edge can reach
    the obstacle. Here a node's tunnel must stay clear for the body: P_n is the largest candidate with
    P_n R + body_offset <= the smallest exact obstacle distance along the segment that ENDS at the node
    (sampled every ``spacing`` m; node 0 uses its own point). body_offset: the body's half width plus a
    margin for localization error (m). P_n never drops below ``step``.
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    cands = precision_candidates(step)
    cap = robot_size + body_offset + grid.resolution
    clear = obstacle_distance(grid, xy[:1], cap)
    per_segment = [clear]
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        n = max(2, int(np.ceil(np.hypot(*(b - a)) / spacing)) + 1)
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        per_segment.append(np.array([obstacle_distance(grid, pts, cap).min()]))
    seg_clear = np.concatenate(per_segment)  # (N,)
    free = cands[None, :] * robot_size + body_offset <= seg_clear[:, None]
    n_free = np.sum(np.cumprod(free, axis=1), axis=1)
    return np.where(n_free > 0, cands[np.maximum(n_free - 1, 0)], cands[0])
